"""Fold a policy run's evaluation into results.json (``policy``).

    python experiments/latent/process_gpu.py --results DIR [--label "what run this is"] [--key policy]

Reads ``policy_eval.json``, ``summary.json`` and ``timing.json`` that ``gpu_run.sh`` wrote into DIR and
stores, under ``results.json["policy"]``: ``gait_recognition_rate`` {gait: rate}, ``vel_error_mps``, the
per-gait velocity errors, fall rates, style agreement and classifier confusion, the training iterations
and wall time, the GPU, whether the bar (every gait >= 0.8, velocity error <= 0.15 m/s) is met, and
``results.json["provenance"]["policy"]`` (this checkout's commit, the evaluation's device, the label,
today's date).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def train_totals(d: Path, summary: dict) -> dict:
    """The training over all of its calls: ``gpu_run.sh`` RESUME=1 keeps the earlier calls' summaries
    as ``summary_partK.json``, and each call counts its own iterations and wall time."""
    parts = [json.loads(p.read_text()) for p in sorted(d.glob("summary_part*.json"),
                                                        key=lambda p: int(p.stem.removeprefix("summary_part")))]
    calls = parts + [summary]
    iterations = sum(c["iterations"] for c in calls)
    wall = sum(c["wall_time_s"] for c in calls)
    return {"iterations": iterations, "wall_time_s": wall, "num_envs": summary["num_envs"],
            "env_steps_per_s": sum(c["env_steps_per_s"] * c["wall_time_s"] for c in calls) / wall,
            "gpu": summary.get("gpu", ""), "calls": len(calls),
            "iterations_per_call": [c["iterations"] for c in calls]}


def main(argv=None) -> int:
    a = argparse.ArgumentParser(description=__doc__)
    a.add_argument("--results", required=True, help="the OUT folder of gpu_run.sh")
    a.add_argument("--label", default="GPU run: OUT=... bash experiments/latent/gpu_run.sh",
                   help="what run this is (stored as policy.run)")
    a.add_argument("--key", default="policy", help="results.json key to store it under (e.g. policy_amp for the "
                                                   "latent-style-go1-amp run)")
    args = a.parse_args(argv)
    d = Path(args.results)
    missing = [name for name in ("policy_eval.json", "summary.json") if not (d / name).is_file()]
    if missing:
        print(f"error: --results: {d} lacks {', '.join(missing)} (the outputs of experiments/latent/gpu_run.sh); "
              f"results.json is left as it is", file=sys.stderr)
        return 2
    ev = json.loads((d / "policy_eval.json").read_text())
    summary = json.loads((d / "summary.json").read_text())
    timing = json.loads((d / "timing.json").read_text()) if (d / "timing.json").exists() else {}
    gaits = ev["gaits"]
    per = lambda key: {g: ev[f"{key}/{g}"] for g in gaits}
    policy = {
        "gait_recognition_rate": per("gait_recognition_rate"),
        "vel_error_mps": ev["vel_error_mps"],
        "vel_error_mps_per_gait": per("vel_error_mps"),
        "yaw_rate_error_radps": ev["yaw_rate_error_radps"],
        "fall_rate": per("fall_rate"),
        "style_agreement": per("style_agreement"),
        "style_agreement_stepping": per("style_agreement_stepping") if f"style_agreement_stepping/{gaits[0]}" in ev else None,
        "style_cluster_agreement": per("style_cluster_agreement") if f"style_cluster_agreement/{gaits[0]}" in ev else None,
        "confusion": {g: {k.split("/")[2]: v for k, v in ev.items() if k.startswith(f"confusion/{g}/")} for g in gaits},
        "eval": {k: ev[k] for k in ("num_envs", "steps", "rollout_s", "settle_s", "device", "gpu")},
        "task": summary.get("task", ""),
        "train": train_totals(d, summary),
        "timing": timing,
        "run": args.label,
        "results_dir": str(d.resolve().relative_to(HERE.parents[1]) if d.resolve().is_relative_to(HERE.parents[1]) else d),
    }
    sys.path.insert(0, str(HERE.parents[1]))
    from tools.latent import git_state

    commit, _ = git_state(HERE.parents[1], "tasks/latent_style")
    policy["meets_issue_bar"] = bool(min(policy["gait_recognition_rate"].values()) >= 0.8
                                     and policy["vel_error_mps"] <= 0.15)
    path = HERE / "results.json"
    results = json.loads(path.read_text()) if path.exists() else {}
    results[args.key] = policy
    results.setdefault("provenance", {})[args.key] = {"git_commit": commit, "device": ev.get("gpu") or ev["device"],
                                                      "command": args.label, "date": time.strftime("%Y-%m-%d")}
    path.write_text(json.dumps(results, indent=1))
    print(json.dumps({k: policy[k] for k in ("gait_recognition_rate", "vel_error_mps", "meets_issue_bar")}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
