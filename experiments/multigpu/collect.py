"""Fold one run of ``run.sh`` into ``results.json``: multi-GPU throughput against one GPU.

    python experiments/multigpu/collect.py DIR [--out experiments/multigpu/results.json]

DIR holds ``one_gpu.json`` and ``ranks_N.json`` (the two trainings' summary.json). Scaling efficiency
is the N-rank run's env-steps/s (all ranks) over N times the one-GPU run's; with N = 1 it is what the
distributed wiring costs by itself.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _load(path: Path) -> dict:
    try:
        summary = json.loads(path.read_text())
    except FileNotFoundError:
        raise SystemExit(f"error: {path} is missing (run.sh writes it; did that training fail? see its *_log.txt)") from None
    except json.JSONDecodeError as e:
        raise SystemExit(f"error: {path} is not JSON ({e})") from None
    for key in ("env_steps_per_s", "world_size", "num_envs", "iterations", "wall_time_s"):
        if key not in summary:
            raise SystemExit(f"error: {path} has no '{key}' (expected a legged_lab.train summary.json)")
    return summary


def fold(run_dir: Path) -> dict:
    one = _load(run_dir / "one_gpu.json")
    multi_files = sorted(run_dir.glob("ranks_*.json"))
    if len(multi_files) != 1:
        raise SystemExit(f"error: {run_dir} should hold exactly one ranks_N.json, found {len(multi_files)}")
    multi = _load(multi_files[0])
    n = int(multi["world_size"])
    err = lambda s: s.get("eval", {}).get("lin_vel_error_mps")
    return {
        "task": one["task"], "gpu": one.get("gpu", ""), "n_gpus": n, "num_envs_per_gpu": one["num_envs"],
        "one_gpu_env_steps_per_s": one["env_steps_per_s"],
        "multi_gpu_env_steps_per_s": multi["env_steps_per_s"],
        "scaling_efficiency": multi["env_steps_per_s"] / (n * one["env_steps_per_s"]),
        "one_gpu_iterations": one["iterations"], "multi_gpu_iterations": multi["iterations"],
        "one_gpu_wall_time_s": one["wall_time_s"], "multi_gpu_wall_time_s": multi["wall_time_s"],
        "one_gpu_lin_vel_error_mps": err(one), "multi_gpu_lin_vel_error_mps": err(multi),
        "command": "OUT=DIR bash experiments/multigpu/run.sh; python experiments/multigpu/collect.py DIR",
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--out", type=Path, default=HERE / "results.json")
    a = ap.parse_args(argv)
    result = fold(a.run_dir)
    a.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
