"""Fold the bench files of one GPU session into experiments/bench/results.json and results.md.

    python experiments/bench/collect.py DIR [DIR ...]

Each DIR holds what experiments/bench/gpu_bench.sh wrote ($OUT of its calls): bench_TASK_N_cuda.json
(captured step), bench_TASK_4096_cuda_eager.json (torch eager, physics captured: the step before
this work), mjlab_4096_cuda.json, and optionally a velocity training summary (time to train).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from legged_lab.envs.env import COMPILED_PARTS

HERE = Path(__file__).parent
ISSUE_RATIO, ISSUE_MJLAB_FACTOR, ISSUE_TRAIN_S = 0.85, 1.5, 300.0


def _load(dirs: list[Path], pattern: str) -> list[dict]:
    found = []
    for d in dirs:
        found += [json.loads(p.read_text()) | {"file": p.name} for p in sorted(d.glob(pattern))]
    return found


def main(dirs: list[Path]) -> dict:
    found = _load(dirs, "bench_*_cuda*.json")
    # Before 2026-12-12 23:00 raw physics was a stand-alone loop whose worlds had fallen: no ratio from those.
    runs = [r for r in found if "raw_physics_method" in r]
    if not runs:
        sys.exit(f"no bench_*_cuda*.json with in-rollout raw physics in {', '.join(map(str, dirs))}")
    gpu = runs[0]["gpu"]
    dirs = [Path(d) for d in dirs]
    rows = []
    for r in runs:
        # files before 2026-12-21 have no step_compiled; their command says whether compile_step was on
        compiled = r.get("step_compiled")
        if compiled is None:
            compiled = "all" if "env.compile_step=true" in r["command"] else "none"
        else:
            compiled = {0: "none", len(COMPILED_PARTS): "all"}.get(len(compiled), ",".join(compiled))
        rows.append({"torch_compile": compiled} | {k: r.get(k) for k in (
            "task", "num_envs", "step_captured", "capture_mode", "decimation", "raw_physics_steps_per_s", "raw_physics_method",
            "raw_physics_standalone_steps_per_s", "env_steps_per_s",
            "env_physics_steps_per_s", "overhead_ratio", "physics_ms_per_env_step", "env_ms_per_env_step",
            "torch_graphs_ms_per_env_step", "ppo_env_steps_per_s", "ppo_collect_s", "ppo_learn_s", "ppo_collect_env_step_s",
            "ppo_env_ms_per_env_step", "gpu", "command")})
    mjlab = _load(dirs, "mjlab_*_cuda.json")
    # ours from the run right after mjlab's, on the same machine (gpu_bench.sh mjlab writes both in one folder)
    mjlab_dirs = [d for d in dirs if list(d.glob("mjlab_*_cuda.json"))]
    ours_4096 = [r for r in _load(mjlab_dirs, "bench_velocity-go1_4096_cuda.json") if r["step_captured"]]
    result = {"gpu": gpu, "versions": runs[0]["versions"], "runs": rows}
    if mjlab:
        m = mjlab[-1]
        result["mjlab_env_steps_per_s"] = m["mjlab_env_steps_per_s"]
        result["mjlab"] = {k: m[k] for k in ("task", "num_envs", "decimation", "physics_timestep_s", "versions",
                                             "command", "repeats", "gpu")}
        result["mjlab"]["folder"] = str(mjlab_dirs[-1].resolve().relative_to(HERE.resolve())) if \
            mjlab_dirs[-1].resolve().is_relative_to(HERE.resolve()) else str(mjlab_dirs[-1])
        if ours_4096:
            result["velocity_go1_over_mjlab_env_steps"] = ours_4096[-1]["env_steps_per_s"] / m["mjlab_env_steps_per_s"]
    train = json.loads((HERE.parent / "velocity" / "results.json").read_text())
    result["time_to_train_s"] = train.get("time_to_train_error_below_0.2_s")
    result["time_to_train_source"] = "experiments/velocity/results.json: wall time until the training-batch lin-vel error first fell below 0.2 m/s; its eval error at the end of the run was " + str(train.get("lin_vel_error_mps")) + " m/s, on " + str(train.get("gpu"))
    # the verdict reads the default layout; a split-layout row is the A/B beside it
    default = [r for r in rows if r["step_captured"] and r.get("capture_mode") != "split"]
    result["overhead_ratio_min"] = min(r["overhead_ratio"] for r in default or [r for r in rows if r["step_captured"]])
    (HERE / "results.json").write_text(json.dumps(result, indent=2) + "\n")

    lines = [f"# GPU speed ({gpu})", "",
             "| task | envs | step | torch.compile | raw physics steps/s | env-steps/s | implied physics steps/s | ratio | "
             "physics ms / step | env ms / step | torch graphs ms / step | PPO env-steps/s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        graphs = f"{r['torch_graphs_ms_per_env_step']:.2f}" if r["torch_graphs_ms_per_env_step"] else "-"
        lines.append(f"| {r['task']} | {r['num_envs']} | {(r.get('capture_mode') or 'captured') if r['step_captured'] else 'eager'} | {r['torch_compile']} | "
                     f"{r['raw_physics_steps_per_s']:.3g} | {r['env_steps_per_s']:.3g} | "
                     f"{r['env_physics_steps_per_s']:.3g} | {r['overhead_ratio']:.2f} | "
                     f"{r['physics_ms_per_env_step']:.2f} | {r['env_ms_per_env_step']:.2f} | {graphs} | "
                     f"{r['ppo_env_steps_per_s']:.3g} |")
    if mjlab:
        lines += ["", f"mjlab {result['mjlab']['task']} at 4096 envs: {result['mjlab_env_steps_per_s']:.3g} env-steps/s"
                  + (f"; velocity-go1 / mjlab = {result['velocity_go1_over_mjlab_env_steps']:.2f}"
                     if "velocity_go1_over_mjlab_env_steps" in result else "")
                  + f" (`{result['mjlab']['folder']}`: mjlab's run and ours right after it, on that machine)"]
    (HERE / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return result


if __name__ == "__main__":
    main([Path(a) for a in sys.argv[1:]] or [HERE])
