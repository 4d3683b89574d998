"""How much constraint-solver work each task's physics step does, under the zero policy and under random actions.

    python experiments/bench/solver_work.py [--tasks velocity-go1 mimoc-go1] [--num-envs 256]
        [--steps 150] [--action-std 0 1] [--device cpu] [--out experiments/bench/results.json]

Rolls each task out with zero actions, as ``legged_lab.bench`` does, and with seeded Gaussian
actions of each ``--action-std`` (policy action units: what PPO's noise does early in training),
and counts per physics step the solver iterations of every world, the active contacts and the
constraint rows (``tools.bench.solver_work``). It explains a raw-physics gap between tasks that
share a robot model, and the gap between the zero-policy env and the env inside PPO's collection;
it times nothing. Writes the ``solver_work`` section of ``--out``. (Flags, not key=value: the
command recorded in results.json reruns as written.)
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # the checkout's packages, not an installed copy

from tools.bench import git_commit, solver_work, update_section  # noqa: E402


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", nargs="+", default=["velocity-go1", "mimoc-go1"])
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--steps", type=int, default=150, help="env steps per task")
    parser.add_argument("--action-std", type=float, nargs="+", default=[0.0, 1.0],
                        help="std of the Gaussian actions, policy action units (0: zero policy)")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--out", type=Path, default=HERE / "results.json")
    args = parser.parse_args(argv)
    if args.num_envs < 1 or args.steps < 1:
        parser.error(f"--num-envs and --steps: expected positive integers, got {args.num_envs} and {args.steps}")
    if any(not (s >= 0) for s in args.action_std):
        parser.error(f"--action-std: expected numbers >= 0, got {args.action_std}")
    rows = [solver_work(task, args.num_envs, args.steps, args.device, std) for task in args.tasks for std in args.action_std]
    command = (f"python experiments/bench/solver_work.py --tasks {' '.join(args.tasks)} --num-envs {args.num_envs} "
               f"--steps {args.steps} --action-std {' '.join(f'{s:g}' for s in args.action_std)} --device {args.device}")
    result = {"what": __doc__.split("\n\n")[0], "rows": rows, "provenance": {
        "commit": git_commit(HERE), "date": datetime.datetime.now(datetime.timezone.utc).date().isoformat(),
        "device": f"{args.device} ({platform.processor() or platform.machine()}, {os.cpu_count()} cores)",
        "command": command}}
    update_section(args.out, "solver_work", result)
    for r in rows:
        print(f"{r['task']} (action std {r['action_std']:g}): iterations mean {r['iterations_mean_over_worlds']}, max over worlds "
              f"{r['iterations_max_over_worlds']}, rows {r['constraint_rows_per_world']['mean']}")
    return result


if __name__ == "__main__":
    main()
