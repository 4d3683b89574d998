"""Side check (session 34, CPU): which command axis the no-torque policy misses on the sweep.

Snapshots read from /tmp/s34eval (links to both runs' *_snapshots.pt, not in git). Output: axis_check.txt.
"""
import json
import sys

sys.path.insert(0, "experiments/mimoc")
sys.path.insert(0, ".")
import dataclasses
from pathlib import Path

import evaluate as ev
import sim2sim

from tools.reference.commands import ROBOT_RANGES

full = ROBOT_RANGES["go1"]
print(full)
res = {}
for tag, task, it in (("go1", "mimoc-go1", 640), ("go1_no_torque", "mimoc-go1-no_torque", 639)):
    snaps = ev.load_snapshots(Path(f"/tmp/s34eval/{tag}_snapshots.pt"))
    make_for, _ = sim2sim.snapshot_factory(task, snaps[it]["state"])
    f = make_for(snaps[it]["state"])
    r = sim2sim.evaluate("go1", f, sim2sim.SETTINGS["train"], 24.0, 0.0, 3.0, seed=0)
    out = {"sweep": {k: round(r[k], 3) for k in ("vel_rms_error_mps", "vx_rms_error_mps", "vy_rms_error_mps", "yaw_rate_rms_error_radps")}}
    for axis in ("vx", "vy", "yaw_rate"):
        kw = {a: (0.0, 0.0) for a in ("vx", "vy", "yaw_rate") if a != axis}
        rr = dataclasses.replace(full, **kw)
        r = sim2sim.evaluate("go1", f, sim2sim.SETTINGS["train"], 24.0, 0.0, 3.0, seed=0, ranges=rr)
        out[axis + "_only"] = {k: round(r[k], 3) for k in ("vel_rms_error_mps", "vx_rms_error_mps", "vy_rms_error_mps", "yaw_rate_rms_error_radps")}
    res[f"{tag}@{it}"] = out
    print(tag, it, json.dumps(out), flush=True)
