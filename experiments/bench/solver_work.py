"""How much constraint-solver work each task's physics step does, under the zero policy and under random actions.

    python experiments/bench/solver_work.py [--tasks velocity-go1 mimoc-go1] [--num-envs 256]
        [--steps 150] [--action-std 0 1] [--device cpu] [--out experiments/bench/solver_work.json]

MuJoCo Warp solves all worlds in one loop that runs until the last world converges, so a
physics step costs about the *largest* iteration count over the worlds, not the mean. This script
rolls each task out with zero actions, as ``legged_lab.bench`` does, and with Gaussian actions of
each ``--action-std`` (policy action units, seeded: what PPO's noise does early in training), and
records per physics step the solver iterations of every world, the active contacts and the
constraint rows. It explains a raw-physics gap between tasks that share a robot model, and the gap
between the zero-policy env and the env inside PPO's collection; it times nothing.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import platform
from pathlib import Path

import torch

from legged_lab.runner import load_run_cfg, make_env


def write_result(out: Path, doc: str, **fields) -> dict:
    """Write a bench script's result to ``out`` as JSON and return it: ``what`` (the first paragraph
    of the script's docstring ``doc``), ``machine``, then ``fields`` in the order given."""
    result = {"what": doc.split("\n\n")[0], "machine": platform.processor() or platform.machine(), **fields}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    return result


@contextlib.contextmanager
def physics_hook(sim, hook):
    """Within the block each physics launch of the env step goes through ``hook(physics_step)``,
    which must call it once; the env's own step is put back afterwards."""
    physics_step = sim.physics_step
    sim.physics_step = lambda: hook(physics_step)
    try:
        yield
    finally:
        sim.physics_step = physics_step


def gaussian_actions(env, steps: int, action_std: float, seed: int):
    """``steps`` seeded action batches (num_envs, num_actions) drawn from N(0, action_std^2), policy
    action units: 0 is the bench's zero policy, 1 about PPO's sampling in its first iterations."""
    generator = torch.Generator(device=env.device).manual_seed(seed)
    for _ in range(steps):
        yield action_std * torch.randn(env.num_envs, env.num_actions, device=env.device, generator=generator)


def solver_work(task: str, num_envs: int, steps: int, device: str, action_std: float = 0.0, seed: int = 0) -> dict:
    """Per-physics-step solver statistics of ``steps`` env steps of ``task`` under actions drawn from
    N(0, action_std^2) (0: the zero policy)."""
    env = make_env(load_run_cfg([f"task={task}", f"device={device}", f"env.num_envs={num_envs}", f"seed={seed}"]))
    sim = env.sim
    niter, nefc, nacon = [], [], []

    def recorded_step(physics_step):
        physics_step()
        # Host copies are fine here: this is a diagnostic, not a timed or training step.
        niter.append(torch.from_numpy(sim.data.solver_niter.numpy().copy()))
        nefc.append(torch.from_numpy(sim.data.nefc.numpy().copy()))
        nacon.append(int(sim.data.nacon.numpy()[0]))

    with physics_hook(sim, recorded_step):
        env.reset()
        for actions in gaussian_actions(env, steps, action_std, seed):
            env.step(actions)
    iterations = torch.stack(niter).float()  # (physics steps, num_envs)
    rows = torch.stack(nefc).float()
    worst = iterations.max(dim=1).values
    q = torch.tensor([0.5, 0.9, 0.99])

    def quantiles(x: torch.Tensor) -> dict:
        return dict(zip(("median", "p90", "p99"), [round(v, 2) for v in torch.quantile(x, q).tolist()]))

    return {
        "task": task, "action_std": action_std, "num_envs": num_envs, "env_steps": steps, "physics_steps": len(niter),
        "timestep_s": float(env.mj_model.opt.timestep), "solver_iterations_cap": int(env.mj_model.opt.iterations),
        "episode_length_s": float(env.cfg.episode_length_s),
        "iterations_mean_over_worlds": round(iterations.mean().item(), 3),
        "iterations_max_over_worlds": quantiles(worst) | {"mean": round(worst.mean().item(), 3)},
        # what a 10- or 20-iteration cap (mjlab's velocity tasks use 10) would cut off
        "world_steps_over_10_iterations": round((iterations > 10).float().mean().item(), 5),
        "world_steps_over_20_iterations": round((iterations > 20).float().mean().item(), 5),
        "steps_with_a_world_over_10": round((worst > 10).float().mean().item(), 4),
        "constraint_rows_per_world": {"mean": round(rows.mean().item(), 2)},
        "active_contacts_all_worlds": {"mean": round(sum(nacon) / len(nacon), 1)},
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", nargs="+", default=["velocity-go1", "mimoc-go1"])
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--steps", type=int, default=150, help="env steps per task")
    parser.add_argument("--action-std", type=float, nargs="+", default=[0.0, 1.0],
                        help="std of the Gaussian actions, policy action units (0: zero policy)")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "solver_work.json")
    args = parser.parse_args(argv)
    if args.num_envs < 1 or args.steps < 1:
        parser.error(f"--num-envs and --steps: expected positive integers, got {args.num_envs} and {args.steps}")
    if any(not (s >= 0) for s in args.action_std):
        parser.error(f"--action-std: expected numbers >= 0, got {args.action_std}")
    rows = [solver_work(task, args.num_envs, args.steps, args.device, std) for task in args.tasks for std in args.action_std]
    result = write_result(args.out, __doc__, command="python experiments/bench/solver_work.py "
                          f"--tasks {' '.join(args.tasks)} --num-envs {args.num_envs} --steps {args.steps} "
                          f"--action-std {' '.join(f'{s:g}' for s in args.action_std)} --device {args.device}",
                          rows=rows)
    for r in rows:
        print(f"{r['task']} (action std {r['action_std']:g}): iterations mean {r['iterations_mean_over_worlds']}, max over worlds "
              f"{r['iterations_max_over_worlds']}, rows {r['constraint_rows_per_world']['mean']}")
    return result


if __name__ == "__main__":
    main()
