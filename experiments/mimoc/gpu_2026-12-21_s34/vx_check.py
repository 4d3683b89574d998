"""Side check (session 34, CPU): forward (0 -> 1.0 m/s) and backward (0 -> -0.6 m/s) steps alone.

Snapshots read from /tmp/s34eval (not in git). Output: axis_check.txt.
"""
import dataclasses
import sys

sys.path.insert(0, "experiments/mimoc")
sys.path.insert(0, ".")
from pathlib import Path

import evaluate as ev
import sim2sim

from tools.reference.commands import ROBOT_RANGES

full = ROBOT_RANGES["go1"]
for tag, task, it in (("go1", "mimoc-go1", 640), ("go1_no_torque", "mimoc-go1-no_torque", 639)):
    snaps = ev.load_snapshots(Path(f"/tmp/s34eval/{tag}_snapshots.pt"))
    make_for, _ = sim2sim.snapshot_factory(task, snaps[it]["state"])
    f = make_for(snaps[it]["state"])
    for name, vx in (("vx_fwd_1.0", (0.0, 1.0)), ("vx_back_0.6", (-0.6, 0.0))):
        rr = dataclasses.replace(full, vx=vx, vy=(0.0, 0.0), yaw_rate=(0.0, 0.0))
        r = sim2sim.evaluate("go1", f, sim2sim.SETTINGS["train"], 9.0, 0.0, 3.0, seed=0, ranges=rr)
        print(tag, it, name, round(r["vx_rms_error_mps"], 3), round(r["vel_rms_error_mps"], 3), flush=True)
