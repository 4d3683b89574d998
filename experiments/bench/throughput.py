"""Fold what training sees into experiments/bench/results.json, section ``training_throughput``.

    python experiments/bench/throughput.py DIR [--commit HASH] [--out experiments/bench/results.json]

``DIR`` holds, from the GPU calls of ``experiments/gpu/call.sh`` (solvercap and two trainings of
each solver setting):

- ``SETTING/bench_velocity-go1_4096_cuda.json``: ``legged_lab.bench`` with the zero, Gaussian and
  policy action sources, for each solver ``SETTING`` (``default``: the model's 100/50 iterations;
  ``capN``: ``env.scene.solver_iterations=N``);
- ``SETTING/train/summary.json``: velocity-go1, 4096 worlds, 240 s of training, seed 1;
- ``SETTING/train60/summary.json``: the same with 60 s;
- ``SETTING/sim2sim/{train,sim2sim}.json``: that setting's policy in plain MuJoCo C
  (``experiments/mimoc/sim2sim.py --robot go1 --policy P.onnx --setting S --duration 30``).

Per setting it writes the keys of the throughput issue: ``env_steps_per_s_by_action``,
``ppo_env_steps_per_s``, ``ppo_collect_s``, ``ppo_update_s``, ``time_to_0p1_mps_s`` (training wall time
from the end of the first iteration, which holds the compile and capture, to the first iteration
whose training-batch lin-vel error is under 0.1 m/s), the deterministic evaluations after 60 s and
240 s, and the sim2sim figures, with ``gpu`` and provenance.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from tools.bench import file_date, git_commit, update_section  # noqa: E402

SIM2SIM_KEYS = ("vel_rms_error_mps", "yaw_rate_rms_error_radps", "falls", "torque_rms_Nm", "torque_rate_rms_Nm_per_s")


def time_to(history: list[dict], below_mps: float) -> dict:
    """Wall time from the end of the first iteration to the first whose training error is under ``below_mps``."""
    start = history[0]["wall_time_s"]
    hit = next((h for h in history if h["lin_vel_error_mps"] < below_mps), None)
    return {"first_iteration_s": start, "iteration": hit["iteration"] if hit else None,
            "after_first_iteration_s": hit["wall_time_s"] - start if hit else None}


def setting_figures(folder: Path) -> dict:
    bench = json.loads(next(folder.glob("bench_*.json")).read_text())
    train = json.loads((folder / "train/summary.json").read_text())
    train60 = json.loads((folder / "train60/summary.json").read_text())
    reached = time_to(train["history"], 0.1)
    return {
        "bench_command": bench["command"],
        "env_steps_per_s_by_action": bench["env_steps_per_s_by_action"],
        "ppo_env_steps_per_s": bench["ppo_env_steps_per_s"],
        "ppo_collect_s": bench["ppo_collect_s"],
        "ppo_collect_env_step_s": bench["ppo_collect_env_step_s"],
        "ppo_collect_inference_s": bench["ppo_collect_inference_s"],
        "ppo_collect_storage_s": bench["ppo_collect_storage_s"],
        "ppo_update_s": bench["ppo_update_s"],
        "ppo_update_minibatch_s": bench["ppo_update_minibatch_s"],
        "training_env_steps_per_s": train["env_steps_per_s"],
        "time_to_0p1_mps_s": reached["after_first_iteration_s"],
        "time_to_0p1_mps": reached | {"measure": "training-batch lin-vel error window, not the deterministic evaluation"},
        "eval_after_240_s": train["eval"] | {"iterations": train["iterations"]},
        "eval_after_60_s": train60["eval"] | {"iterations": train60["iterations"]},
        "sim2sim": {s: {k: json.loads((folder / f"sim2sim/{s}.json").read_text())[k] for k in SIM2SIM_KEYS}
                    for s in ("train", "sim2sim") if (folder / f"sim2sim/{s}.json").exists()},
        "gpu": bench["gpu"],
        "date": file_date(folder / "train/summary.json"),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", type=Path)
    ap.add_argument("--commit", default=None)
    ap.add_argument("--out", type=Path, default=HERE / "results.json")
    ap.add_argument("--note", default="", help="what the reader must know about these runs")
    a = ap.parse_args(argv)
    settings = {d.name: setting_figures(d) for d in sorted(a.dir.iterdir()) if d.is_dir()}
    section = {"what": "velocity-go1 at 4096 worlds as training sees it: the env under three action sources, the "
                       "PPO iteration split, time to a tracking error, and the policies in plain MuJoCo C",
               "settings": settings, "note": a.note,
               "provenance": {"commit": a.commit or git_commit(HERE),
                              "device": next(iter(settings.values()))["gpu"],
                              "command": "python experiments/bench/throughput.py " + " ".join(argv or sys.argv[1:])}}
    update_section(a.out, "training_throughput", section)
    for name, s in settings.items():
        by = s["env_steps_per_s_by_action"]
        print(f"{name}: env {by['zero']['env_steps_per_s']:.3g}/{by['gaussian']['env_steps_per_s']:.3g}/"
              f"{by.get('policy', {}).get('env_steps_per_s', float('nan')):.3g} env-steps/s (zero/gaussian/policy), "
              f"PPO {s['ppo_env_steps_per_s']:.3g}, training {s['training_env_steps_per_s']:.3g}, "
              f"to 0.1 m/s {s['time_to_0p1_mps_s']} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
