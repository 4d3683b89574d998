"""CLI: plan a jump, report the solve, check it in MuJoCo.

    python -m tools.trajopt robot=mini_cheetah distance=0.35 yaw=0 height=0 jump=0.3 final_yaw=0 [out=plan.npz]

Keys: robot (mini_cheetah, go1), the five command parameters (see ``command.RANGES``), out (save
the plan as .npz; an existing file is kept unless overwrite=1), kp / kd (tracking gains), rear_last (1 / 0).
"""

from __future__ import annotations

import sys
import time

from legged_lab.utils.cli_args import key_values, number, refuse_to_replace

from .command import RANGES, JumpCommand
from .model import load
from .schedule import Schedule
from .simulate import KD, KP, rollout
from .solve import JumpSolver


def main(argv: list[str]) -> int:
    try:
        args = key_values(argv, __doc__)
        known = set(RANGES) | {"robot", "out", "overwrite", "kp", "kd", "rear_last"}
        unknown = set(args) - known
        if unknown:
            raise ValueError(f"unknown keys {sorted(unknown)}; known: {sorted(known)}")
        cmd = JumpCommand(**{k: number(args, k, 0.0) for k in RANGES if k in args}).validate()
        kp, kd = number(args, "kp", KP, "N m/rad", lowest=0), number(args, "kd", KD, "N m s/rad", lowest=0, above=False)
        if "out" in args:  # np.savez adds the suffix; checked before the solve, not after it
            args["out"] = args["out"] if args["out"].endswith(".npz") else args["out"] + ".npz"
            refuse_to_replace([args["out"]], args)
        t0 = time.perf_counter()
        model = load(args.get("robot", "mini_cheetah"))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    solver = JumpSolver(model, Schedule(rear_last=args.get("rear_last", "1") != "0"))
    print(f"robot {model.robot.name} ({model.mass:.3f} kg), command {cmd.as_dict()}")
    print(f"model + transcription built in {time.perf_counter() - t0:.2f} s")
    plan = solver.solve(cmd)
    print(f"IPOPT: {plan.status} in {plan.iterations} iterations, {plan.solve_time:.2f} s "
          f"(max constraint violation {plan.max_violation:.1e})")
    if "out" in args:
        plan.save(args["out"])
        print(f"plan written to {args['out']}")
    result, _ = rollout(model, plan.trajectory, cmd, kp=kp, kd=kd)
    print("simulation:", result.summary())
    return 0 if (plan.success and result.success) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
