"""CLI: plan a jump, report the solve, check it in MuJoCo.

    python -m tools.trajopt robot=mini_cheetah distance=0.3 yaw=0 height=0.05 jump=0.7 final_yaw=0 [out=plan.npz]

Keys: robot (mini_cheetah, go1), the five command parameters (see ``command.RANGES``), out (save
the plan as .npz), kp / kd (tracking gains), rear_last (1 / 0).
"""

from __future__ import annotations

import sys
import time

from .command import RANGES, JumpCommand
from .model import load
from .schedule import Schedule
from .simulate import KD, KP, rollout
from .solve import JumpSolver


def main(argv: list[str]) -> int:
    args = {}
    for a in argv:
        if "=" not in a:
            print(__doc__)
            return 2
        k, v = a.split("=", 1)
        args[k] = v
    known = set(RANGES) | {"robot", "out", "kp", "kd", "rear_last"}
    unknown = set(args) - known
    if unknown:
        print(f"unknown keys {sorted(unknown)}; known: {sorted(known)}")
        return 2
    try:
        cmd = JumpCommand(**{k: float(args[k]) for k in RANGES if k in args}).validate()
    except ValueError as e:
        print(e)
        return 2
    t0 = time.perf_counter()
    model = load(args.get("robot", "mini_cheetah"))
    solver = JumpSolver(model, Schedule(rear_last=args.get("rear_last", "1") != "0"))
    print(f"robot {model.robot.name} ({model.mass:.3f} kg), command {cmd.as_dict()}")
    print(f"model + transcription built in {time.perf_counter() - t0:.2f} s")
    plan = solver.solve(cmd)
    print(f"IPOPT: {plan.status} in {plan.iterations} iterations, {plan.solve_time:.2f} s "
          f"(max constraint violation {plan.max_violation:.1e})")
    if "out" in args:
        plan.save(args["out"])
        print(f"plan written to {args['out']}")
    result, _ = rollout(model, plan.trajectory, cmd, kp=float(args.get("kp", KP)), kd=float(args.get("kd", KD)))
    print("simulation:", result.summary())
    return 0 if (plan.success and result.success) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
