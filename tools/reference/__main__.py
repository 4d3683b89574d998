"""python -m tools.reference robot=go1 gait=trot duration=20 out=PATH seed=0 [key=value ...]

Runs the reference controller closed loop in MuJoCo under a scripted command sweep, saves the
dataset (PATH.npz + PATH.json) and prints the baseline report (JSON on stdout).

Keys: robot (go1 | mini_cheetah), gait (trot | pace | bound | stand), duration (s), out (path
without suffix; default out/reference/ROBOT_GAIT_seedN), seed, hold and ramp (s, command
schedule), command=vx,vy,wz (a fixed command instead of the sweep), sweep (1 | 0: 0 skips the axis
sweep, so that the commands after the first stand are all seeded random ones: a held-out set that
does not repeat the sweep every seed shares), vx / vy / yaw_rate = lo,hi
(command ranges), period and duty (gait), horizon and mpc_dt (MPC), quiet (no progress bar),
precision (64 | 32: float bits in the file; 32 halves it, 64 replays bitwise), overwrite (1
replaces an existing dataset at out; without it an existing one is an error), wbc (force |
id: the whole-body step, torque-feasible force allocation or the Pinocchio inverse-dynamics QP;
default per robot and gait, WBC_DEFAULT).

    python -m tools.reference compact src=PATH out=PATH fields=a,b,... [key=value ...]

writes a compact copy of a dataset (only the named fields, lossless) and its provenance.json
entry; keys in ``compact_cli``.
"""

from __future__ import annotations

import json
import math
import sys
import time

from legged_lab.utils.cli_args import key_values, number, refuse_to_replace


def parse(argv: list[str]) -> dict[str, str]:
    try:
        return key_values(argv, __doc__)
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None


KEYS = {"robot", "gait", "duration", "out", "seed", "hold", "ramp", "command", "sweep", "vx", "vy", "yaw_rate", "period", "duty",
        "horizon", "mpc_dt", "quiet", "precision", "wbc", "overwrite"}


# Whole-body step per robot and gait where the inverse-dynamics QP measured better over the 20 s
# default sweep (README table): everything on go1, pace on mini_cheetah (6 falls -> 0). Elsewhere
# the force allocation stays (mini_cheetah bound fell once with the QP, trot was a wash).
WBC_DEFAULT = {("go1", "trot"): "id", ("go1", "pace"): "id", ("go1", "bound"): "id", ("mini_cheetah", "pace"): "id"}


def pair(args: dict[str, str], key: str, size: int = 2, meaning: str = "LOW,HIGH") -> tuple[float, ...]:
    """``key=a,b[,c]`` as floats, or a message that names the key and the expected form."""
    try:
        values = tuple(float(x) for x in args[key].split(","))
    except ValueError:
        values = ()
    if len(values) != size or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{key}: expected {size} comma-separated numbers {meaning}, got {args[key]!r}")
    return values


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        if argv[:1] == ["compact"]:
            from .compact_cli import main as compact_main

            return compact_main(argv[1:])
        return run(argv)
    except (KeyError, ValueError) as e:  # bad robot, gait or value
        print(f"error: {e}", file=sys.stderr)
        return 2


def run(argv=None) -> int:
    args = parse(sys.argv[1:] if argv is None else argv)
    unknown = set(args) - KEYS
    if unknown:
        print(f"error: unknown keys {sorted(unknown)}\n{__doc__}", file=sys.stderr)
        return 2

    from dataclasses import replace

    import numpy as np
    from tqdm import tqdm

    from legged_lab.robots import get_robot

    from . import dataset
    from .commands import ROBOT_RANGES, CommandRanges, CommandSchedule
    from .controller import ControllerCfg
    from .gait import get_gait
    from .mpc import MPCCfg
    from .rollout import Rollout, RolloutCfg, baseline_report

    robot_name = args.get("robot", "go1")
    if robot_name not in ROBOT_RANGES:
        raise ValueError(f"robot: the reference controller is set up for {sorted(ROBOT_RANGES)}, got {robot_name!r}")
    robot = get_robot(robot_name)
    gait = get_gait(args.get("gait", "trot"), number(args, "period", 0, "s", lowest=0) if "period" in args else None,
                    number(args, "duty", 0, lowest=0) if "duty" in args else None)
    duration = number(args, "duration", 20.0, "s", lowest=0)
    seed = number(args, "seed", 0, integer=True)
    ranges = ROBOT_RANGES.get(robot_name, CommandRanges())
    for key in ("vx", "vy", "yaw_rate"):
        if key in args:
            ranges = replace(ranges, **{key: pair(args, key)})
    mpc = MPCCfg()
    if "horizon" in args:
        mpc.horizon = number(args, "horizon", 0, "MPC steps", integer=True, lowest=0)
    if "mpc_dt" in args:
        mpc.dt = number(args, "mpc_dt", 0, "s", lowest=0)
    ctrl = ControllerCfg(mpc=mpc)
    ctrl.wbc.mode = args.get("wbc", WBC_DEFAULT.get((robot_name, gait.name), ctrl.wbc.mode))
    if ctrl.wbc.mode not in ("force", "id"):
        raise ValueError(f"wbc: expected force or id, got {ctrl.wbc.mode!r}")
    fixed = pair(args, "command", 3, "vx,vy,yaw_rate") if "command" in args else None
    sweep = args.get("sweep", "1")
    if sweep not in ("0", "1"):
        raise ValueError(f"sweep: expected 1 (axis sweep first) or 0 (random commands only), got {sweep!r}")
    precision = args.get("precision", "64")
    if precision not in ("64", "32"):
        raise ValueError(f"precision: expected 64 or 32, got {precision!r}")
    commands = CommandSchedule(ranges, duration, hold=number(args, "hold", 2.0, "s", lowest=0, above=False),
                               ramp=number(args, "ramp", 1.0, "s", lowest=0, above=False),
                               seed=seed, sweep=sweep == "1", fixed=fixed)
    out = args.get("out", f"out/reference/{robot_name}_{gait.name}_seed{seed}")
    refuse_to_replace(dataset.paths(out), args)  # before the rollout, which takes minutes
    rcfg = RolloutCfg(duration=duration)
    rollout = Rollout(robot, gait, ctrl, rcfg)
    n = int(round(duration / rollout.control_dt))
    quiet = args.get("quiet", "0") not in ("0", "false", "False")
    t0 = time.perf_counter()
    with tqdm(total=n, desc=f"{robot_name} {gait.name}", unit="step", disable=quiet, file=sys.stderr) as bar:
        log = rollout.run(commands, progress=bar.update)
    wall = time.perf_counter() - t0
    torque_limit = np.asarray(robot.per_joint(robot.torque_limit, "torque_limit"))
    report = baseline_report(log, rcfg.settle, torque_limit)
    report["wall_s"] = round(wall, 2)
    meta = {
        "robot": robot_name,
        "joint_names": list(robot.joint_names),
        "foot_bodies": list(robot.foot_bodies),
        "rates": {"physics_hz": 1.0 / rollout.model.opt.timestep, "control_hz": 1.0 / rollout.control_dt,
                  "log_hz": 1.0 / rollout.control_dt, "mpc_hz": 1.0 / rollout.control_dt, "mpc_dt": mpc.dt,
                  "torque_hold": "zero-order hold over each control step"},
        "gait": {"name": gait.name, "period": gait.period, "duty": gait.duty, "offsets": list(gait.offsets)},
        "command": {"ranges": ranges.to_dict(), "hold": commands.hold, "ramp": commands.ramp, "fixed": list(fixed) if fixed else None, "sweep": sweep == "1",
                    "targets": commands.targets.tolist()},
        "controller": ctrl.to_dict(),
        "rollout": {"duration": duration, "decimation": rcfg.decimation, "fall_height": rcfg.fall_height, "fall_tilt": rcfg.fall_tilt, "settle": rcfg.settle},
        "rigid_body": {"mass": rollout.ctrl.body.mass, "inertia_body": rollout.ctrl.body.inertia_body.tolist(), "com_height": rollout.ctrl.com_height},
        "seed": seed,
        "baseline": report,
        "solver": "OSQP (condensed QP)",
    }
    npz, meta_path = dataset.save(out, log, meta, float_dtype=f"float{precision}")
    print(json.dumps(report, indent=2))
    print(f"wrote {npz} and {meta_path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
