"""Which CoM-feedback gains the simulated jump check uses: landings per gain pair on the dataset.

    python experiments/jump_warmstart/controller_sweep.py [--workers 2]

Replays every converged plan of the dataset's seeds 0-699 (never the benchmark's commands) through
``tools.trajopt.simulate.rollout`` with each pair of (push, landing) CoM gains below, and writes
the landings, flat and over an obstacle, to ``controller_sweep.json`` here. The first row is the
controller before session 4 (feedback during the push only); the defaults of ``simulate`` are the
row ``(None, (150, 20))``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
# (push CoM gains, landing CoM gains); 1/s², 1/s; None: no feedback in that phase
VARIANTS = [((300.0, 40.0), None), (None, None), ((300.0, 40.0), (300.0, 40.0)), ((100.0, 20.0), None),
            (None, (300.0, 40.0)), (None, (150.0, 20.0)), (None, (100.0, 15.0)), (None, (600.0, 60.0)),
            ((100.0, 10.0), (300.0, 40.0)), ((100.0, 10.0), (150.0, 20.0)), ((50.0, 5.0), (150.0, 20.0))]
_W: dict = {}


def _landed(args) -> tuple[bool, list[bool]]:
    command, traj = args
    from tools.trajopt.schedule import Schedule
    from tools.trajopt.simulate import rollout
    from tools.warmstart.encoding import Layout, time_steps
    from tools.warmstart.sampling import from_array

    if not _W:
        from tools.trajopt.model import load

        _W["model"] = load("mini_cheetah")
        _W["layout"] = Layout(Schedule(), _W["model"].n_joints)
    model, cmd = _W["model"], from_array(command)
    plan = _W["layout"].decode(traj.astype(np.float64), time_steps(model, cmd, Schedule()))
    return cmd.has_obstacle, [bool(rollout(model, plan, cmd, com_gains=push, landing_com_gains=land)[0].success)
                              for push, land in VARIANTS]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from tools.warmstart import dataset

    data = dataset.load(str(HERE / "data"), kept_only=False)
    rows = np.flatnonzero(data["opt_success"] & (data["seed"] < 700))
    with ProcessPoolExecutor(a.workers) as pool:
        results = list(pool.map(_landed, [(data["command"][i], data["traj"][i]) for i in rows], chunksize=8))
    obstacle = np.array([r[0] for r in results])
    landed = np.array([r[1] for r in results])  # (plans, variants)
    out = {"plans": len(rows), "obstacle_plans": int(obstacle.sum()),
           "variants": [{"push_com_gains": push, "landing_com_gains": land, "landed": int(landed[:, j].sum()),
                         "landed_flat": int(landed[~obstacle, j].sum()), "landed_obstacle": int(landed[obstacle, j].sum())}
                        for j, (push, land) in enumerate(VARIANTS)],
           "command": "python experiments/jump_warmstart/controller_sweep.py " + " ".join(argv or sys.argv[1:])}
    (HERE / "controller_sweep.json").write_text(json.dumps(out, indent=1) + "\n")
    for v in out["variants"]:
        print(v)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(HERE.parents[1]))
    sys.exit(main())
