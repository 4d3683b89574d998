"""Why an env step costs more inside PPO's collection than under the bench's zero policy.

    python experiments/bench/action_cost.py [--task velocity-go1] [--num-envs 64] [--steps 60]
        [--action-std 0 0.5 1] [--overrides key=value ...] [--device cpu] [--out experiments/bench/action_cost.json]

``legged_lab.bench`` found the env's own steps inside the PPO collection 2-3x slower than in its
zero-policy rollout (CPU and H100). This script steps the env under seeded Gaussian actions of each
``--action-std`` (policy action units: PPO's first iterations sample about std 1) and splits each
env step into its physics launches (timed one by one, as ``bench.physics_in_env`` does) and the rest
(actuator, terms, resets), and counts the worlds reset per step and the solver's largest iteration
count per physics step. With ``--overrides`` (for example ``env.scene.solver_iterations=10``) it
answers what a setting changes in each part. Medians over the steps after a 10-step warm-up. The
step runs uncaptured (``env.capture_step=false``; the physics stays a Warp graph), with a device
sync around each launch, so on a GPU the times are an eager step's, for comparing rows only.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from solver_work import gaussian_actions, physics_hook, write_result

from legged_lab.bench import sync_device
from legged_lab.runner import load_run_cfg, make_env


def action_cost(task: str, num_envs: int, steps: int, action_std: float, device: str, overrides: list[str],
                seed: int = 0, warmup: int = 10) -> dict:
    """Per-env-step medians (ms) of the whole step, its physics launches and the rest, under
    actions N(0, action_std^2) (num_envs, num_actions), and the resets and solver work behind them."""
    # Each physics launch is timed from Python, so the step must call it: no whole-step CUDA graph.
    env = make_env(load_run_cfg([f"task={task}", f"device={device}", f"env.num_envs={num_envs}", f"seed={seed}",
                                 "env.capture_step=false", *overrides]))
    sim, dev = env.sim, env.device
    physics_s, readback_s, iterations = [0.0], [0.0], []

    def timed_physics(physics_step):
        sync_device(dev)
        t0 = time.perf_counter()
        physics_step()
        sync_device(dev)
        t1 = time.perf_counter()
        physics_s[0] += t1 - t0
        iterations.append(sim.data.solver_niter.numpy().max())  # a host copy: left out of every time
        readback_s[0] += time.perf_counter() - t1

    step_ms, physics_ms, resets = [], [], []
    with physics_hook(sim, timed_physics):
        env.reset()
        for t, actions in enumerate(gaussian_actions(env, warmup + steps, action_std, seed)):
            physics_s[0] = readback_s[0] = 0.0
            sync_device(dev)
            t0 = time.perf_counter()
            _, _, done, _ = env.step(actions)
            sync_device(dev)
            if t >= warmup:
                step_ms.append(1e3 * (time.perf_counter() - t0 - readback_s[0]))
                physics_ms.append(1e3 * physics_s[0])
                resets.append(int(done.sum()))
    rest = [s - p for s, p in zip(step_ms, physics_ms)]
    worst = iterations[warmup * env.decimation:]
    return {"action_std": action_std, "overrides": overrides, "num_envs": num_envs, "steps": steps,
            "env_step_ms": round(statistics.median(step_ms), 3), "physics_ms": round(statistics.median(physics_ms), 3),
            "rest_ms": round(statistics.median(rest), 3), "worlds_reset_per_step_mean": round(sum(resets) / len(resets), 3),
            "solver_iterations_largest_world_mean": round(float(sum(worst) / len(worst)), 3)}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="velocity-go1")
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=60, help="timed env steps per row, after 10 of warm-up")
    parser.add_argument("--action-std", type=float, nargs="+", default=[0.0, 0.5, 1.0])
    parser.add_argument("--overrides", nargs="*", default=[], help="task settings for every row, key=value")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "action_cost.json")
    args = parser.parse_args(argv)
    if args.num_envs < 1 or args.steps < 1 or any(not (s >= 0) for s in args.action_std):
        parser.error("--num-envs and --steps: expected positive integers; --action-std: numbers >= 0")
    rows = [action_cost(args.task, args.num_envs, args.steps, s, args.device, args.overrides) for s in args.action_std]
    result = write_result(
        args.out, __doc__, task=args.task, device=args.device,
        command=f"python experiments/bench/action_cost.py --task {args.task} --num-envs {args.num_envs} "
                f"--steps {args.steps} --action-std {' '.join(f'{s:g}' for s in args.action_std)} "
                f"--device {args.device}" + (f" --overrides {' '.join(args.overrides)}" if args.overrides else ""),
        rows=rows)
    for r in rows:
        print(f"std {r['action_std']:g}: step {r['env_step_ms']} ms = physics {r['physics_ms']} + rest {r['rest_ms']}; "
              f"resets/step {r['worlds_reset_per_step_mean']}, solver iterations (largest world) {r['solver_iterations_largest_world_mean']}")
    return result


if __name__ == "__main__":
    main()
