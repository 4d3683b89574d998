"""Side check (session 34, CPU): which command axis the no-torque policy misses on the sweep.

    python experiments/mimoc/gpu_2026-12-21_s34/axis_check.py --snapshots DIR > axis_check.txt

``DIR`` holds both runs' ``go1_snapshots.pt`` (session 32) and ``go1_no_torque_snapshots.pt``
(session 34), the actor snapshots ``gpu_run.sh`` returns; they are not in git. Train setting, no
pushes, seed 0: the whole sweep and each axis alone (24 s each), then forward and backward steps
in vx alone (9 s each).
"""

import argparse
import dataclasses
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE.parents[2]))
import evaluate as ev  # noqa: E402
import sim2sim  # noqa: E402

from tools.reference.commands import ROBOT_RANGES  # noqa: E402

ERRORS = ("vel_rms_error_mps", "vx_rms_error_mps", "vy_rms_error_mps", "yaw_rate_rms_error_radps")
RUNS = (("go1", "mimoc-go1", 640), ("go1_no_torque", "mimoc-go1-no_torque", 639))
"""(tag, task, snapshot index): the snapshots after about 640 iterations of each run."""


def main(argv=None) -> int:
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--snapshots", required=True, help="folder with go1_snapshots.pt and go1_no_torque_snapshots.pt")
    args = a.parse_args(argv)
    folder = Path(args.snapshots)
    missing = [f"{tag}_snapshots.pt" for tag, _, _ in RUNS if not (folder / f"{tag}_snapshots.pt").is_file()]
    if missing:
        print(f"error: --snapshots: {folder} lacks {', '.join(missing)}", file=sys.stderr)
        return 2
    full = ROBOT_RANGES["go1"]
    train = sim2sim.SETTINGS["train"]
    steps = []
    for tag, task, it in RUNS:
        snaps = ev.load_snapshots(folder / f"{tag}_snapshots.pt")
        make_for, _ = sim2sim.snapshot_factory(task, snaps[it]["state"])
        policy = make_for(snaps[it]["state"])
        r = sim2sim.evaluate("go1", policy, train, 24.0, 0.0, 3.0, seed=0)
        out = {"sweep": {k: round(r[k], 3) for k in ERRORS}}
        for axis in ("vx", "vy", "yaw_rate"):
            alone = dataclasses.replace(full, **{o: (0.0, 0.0) for o in ("vx", "vy", "yaw_rate") if o != axis})
            r = sim2sim.evaluate("go1", policy, train, 24.0, 0.0, 3.0, seed=0, ranges=alone)
            out[axis + "_only"] = {k: round(r[k], 3) for k in ERRORS}
        print(tag, it, json.dumps(out), flush=True)
        for name, vx in (("vx_fwd_1.0", (0.0, 1.0)), ("vx_back_0.6", (-0.6, 0.0))):
            step = dataclasses.replace(full, vx=vx, vy=(0.0, 0.0), yaw_rate=(0.0, 0.0))
            r = sim2sim.evaluate("go1", policy, train, 9.0, 0.0, 3.0, seed=0, ranges=step)
            steps.append(f"{tag} {it} {name} {round(r['vx_rms_error_mps'], 3)} {round(r['vel_rms_error_mps'], 3)}")
    print("# vx steps alone (9 s each): tag snapshot-index case vx_rms vel_rms")
    print("\n".join(steps))
    return 0


if __name__ == "__main__":
    sys.exit(main())
