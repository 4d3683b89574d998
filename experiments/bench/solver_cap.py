"""What capping the constraint solver's iterations changes in one physics step (accuracy, not speed).

    python experiments/bench/solver_cap.py [--task velocity-go1] [--num-envs 64] [--steps 100]
        [--action-std 1.0] [--caps 5 10 20] [--every 5] [--out experiments/bench/results.json]

``env.scene.solver_iterations`` caps the iterations of MuJoCo's Newton solver (the Menagerie models
keep MuJoCo's 100; mjlab's velocity tasks run 10). MuJoCo Warp iterates all worlds until the last
converges, so a cap bounds the cost of the hardest world in the batch. This script asks what the
cap costs in physics: it rolls the task out in its own env (seeded Gaussian actions of
``--action-std``, as PPO's noise early in training), keeps the physics state of every world at every
``--every``-th physics step and steps each state once more in plain C MuJoCo with the model's own
limit and with each cap (``tools.bench.record_states``, ``cap_effect``). Speed is measured on the
GPU by ``legged_lab.bench``. Writes the ``solver_cap`` section of ``--out``. (Flags, not key=value:
the command recorded in results.json reruns as written.)
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # the checkout's packages, not an installed copy

from tools.bench import cap_effect, git_commit, record_states, update_section  # noqa: E402

NOTE = ("per state the largest error over the base's 3 linear velocities or over the joints; plain C MuJoCo from "
        "the states the env's MuJoCo Warp rollout reached, with the nominal model (the env's per-world friction "
        "and mass draws are not applied to these steps)")


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="velocity-go1")
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=100, help="env steps of the rollout")
    parser.add_argument("--action-std", type=float, default=1.0, help="policy action units")
    parser.add_argument("--caps", type=int, nargs="+", default=[5, 10, 20])
    parser.add_argument("--every", type=int, default=5, help="keep the state of every n-th physics step")
    parser.add_argument("--out", type=Path, default=HERE / "results.json")
    args = parser.parse_args(argv)
    if min(args.num_envs, args.steps, args.every, *args.caps) < 1 or not args.action_std >= 0:
        parser.error("--num-envs, --steps, --every and --caps: expected positive integers; --action-std: a number >= 0")
    model, states = record_states(args.task, args.num_envs, args.steps, args.action_std, args.every)
    command = (f"python experiments/bench/solver_cap.py --task {args.task} --num-envs {args.num_envs} "
               f"--steps {args.steps} --action-std {args.action_std:g} --caps {' '.join(map(str, args.caps))} "
               f"--every {args.every}")
    result = {"what": __doc__.split("\n\n")[0], **cap_effect(model, states, args.caps), "note": NOTE, "provenance": {
        "commit": git_commit(HERE), "date": datetime.datetime.now(datetime.timezone.utc).date().isoformat(),
        "device": f"cpu ({platform.processor() or platform.machine()}, {os.cpu_count()} cores)", "command": command}}
    update_section(args.out, "solver_cap", result)
    print(json.dumps({k: result[k] for k in ("reference_iterations_used", "step_velocity_change", "caps")}, indent=1))
    return result


if __name__ == "__main__":
    main()
