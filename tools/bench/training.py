"""Training results as records: one ``legged_lab.train`` summary.json as its headline figures, and
the data-parallel scaling of an N-rank run against a one-GPU run."""

from __future__ import annotations

import json
from pathlib import Path

SUMMARY_KEYS = ("env_steps_per_s", "world_size", "num_envs", "iterations", "wall_time_s")


def load_summary(path: str | Path, keys=SUMMARY_KEYS) -> dict:
    """A ``legged_lab.train`` summary.json; a ``ValueError`` that names the file when it is missing,
    not JSON or lacks one of ``keys``."""
    path = Path(path)
    try:
        summary = json.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"{path} is missing (did that training fail? see its log)") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{path} is not JSON ({e})") from None
    for key in keys:
        if key not in summary:
            raise ValueError(f"{path} has no '{key}' (expected a legged_lab.train summary.json)")
    return summary


def scaling(one: dict, multi: dict) -> dict:
    """Throughput of the N-rank run ``multi`` against the one-GPU run ``one`` (both summaries, same
    per-rank settings): scaling efficiency is multi's env-steps/s (all ranks) over N times one's;
    with N = 1 it is what the distributed wiring costs by itself."""
    n = int(multi["world_size"])
    error = lambda s: s.get("eval", {}).get("lin_vel_error_mps")
    return {
        "task": one["task"], "gpu": one.get("gpu", ""), "n_gpus": n, "num_envs_per_gpu": one["num_envs"],
        "one_gpu_env_steps_per_s": one["env_steps_per_s"],
        "multi_gpu_env_steps_per_s": multi["env_steps_per_s"],
        "scaling_efficiency": multi["env_steps_per_s"] / (n * one["env_steps_per_s"]),
        "one_gpu_iterations": one["iterations"], "multi_gpu_iterations": multi["iterations"],
        "one_gpu_wall_time_s": one["wall_time_s"], "multi_gpu_wall_time_s": multi["wall_time_s"],
        "one_gpu_lin_vel_error_mps": error(one), "multi_gpu_lin_vel_error_mps": error(multi),
    }


def fold_scaling(run_dir: str | Path) -> dict:
    """``scaling`` of the two summaries in ``run_dir``: ``one_gpu.json`` and exactly one ``ranks_N.json``."""
    run_dir = Path(run_dir)
    one = load_summary(run_dir / "one_gpu.json")
    multi_files = sorted(run_dir.glob("ranks_*.json"))
    if len(multi_files) != 1:
        raise ValueError(f"{run_dir} should hold exactly one ranks_N.json, found {len(multi_files)}")
    return scaling(one, load_summary(multi_files[0]))


def training_result(summary: dict, error_below_mps: float = 0.2) -> dict:
    """A velocity training's headline figures from its summary: speed, the tracking evaluation, and
    when the training batch's lin-vel error first fell below ``error_below_mps`` (iteration, wall s)."""
    history = summary["history"]
    reached = next((h for h in history if h["lin_vel_error_mps"] < error_below_mps), None)
    ev = summary.get("eval") or {}
    # An evaluation that counted no step (every world fell within its settle time) has null errors.
    rounded = lambda key: None if ev.get(key) is None else round(ev[key], 4)  # noqa: E731
    return {
        "task": summary["task"],
        "iterations": summary["iterations"],
        "wall_time_s": round(summary["wall_time_s"], 1),
        "env_steps_per_s": round(summary["env_steps_per_s"]),
        "lin_vel_error_mps": rounded("lin_vel_error_mps"),
        "ang_vel_error_radps": rounded("ang_vel_error_radps"),
        "falls_per_env_minute": rounded("falls_per_env_minute"),
        "train_lin_vel_error_last_iteration_mps": round(history[-1]["lin_vel_error_mps"], 4) if history else None,
        f"first_iteration_train_error_below_{error_below_mps:g}": reached["iteration"] if reached else None,
        f"time_to_train_error_below_{error_below_mps:g}_s": round(reached["wall_time_s"], 1) if reached else None,
        "num_envs": summary["num_envs"],
        "gpu": summary.get("gpu", ""),
    }
