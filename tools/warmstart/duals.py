"""A second network for the constraint multipliers: the dual half of the network's warm start.

Why: IPOPT started from a good primal guess still has to find the multipliers of the active
constraints (without them even the exact solution as the start takes a solve of ~1 iteration plus
IPOPT's least-squares estimate; with them, none). The dataset's jumps are re-solved from their
stored solutions with ``DUAL_WARM_START_OPTIONS`` (one or two iterations each) to get their
multipliers (the full constraint vector, ``JumpPlan.lam_g``; the heuristic reference's cost, as in
the ``network`` setup), and an MLP like the warm-start network (``network.train``) maps the command
to them. On 60 validation commands (seeds 5,000,000+) the network setup with these multipliers took
37.1 ms instead of 42.0 (5.1 IPOPT iterations instead of 6.6), on 30 obstacle-only ones 133 instead
of 137 ms.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from . import dataset


def multipliers(data_dir: str, robot: str = "mini_cheetah", limit: int = 0) -> dict[str, np.ndarray]:
    """Commands and constraint multipliers of the kept dataset jumps (re-solved from their solutions)."""
    from tools.trajopt.model import load
    from tools.trajopt.solve import JumpSolver

    from .encoding import Layout, time_steps
    from .evaluate import DUAL_WARM_START_OPTIONS
    from .sampling import from_array

    data = dataset.load(data_dir)
    model = load(robot)
    solver = JumpSolver(model, ipopt_options=DUAL_WARM_START_OPTIONS, compiled=True)
    layout = Layout(solver.schedule, model.n_joints)
    x, lam, seeds = [], [], []
    n = len(data["command"]) if limit <= 0 else min(limit, len(data["command"]))
    for i in range(n):
        cmd = from_array(data["command"][i])
        guess = layout.decode(data["traj"][i].astype(np.float64), time_steps(model, cmd, solver.schedule))
        plan = solver.solve(cmd, guess=guess)
        if plan.success:
            x.append(data["command"][i])
            lam.append(plan.lam_g)
            seeds.append(int(data["seed"][i]))
    return {"command": np.array(x, dtype=np.float64), "lam_g": np.array(lam), "seed": np.array(seeds)}


def train_from_dir(data_dir: str, out_path: str, epochs: int = 600, seed: int = 0, by_kind: bool = False) -> dict:
    """``by_kind``: one multiplier network per command kind (``network.KindSplitNet``)."""
    from .network import train, train_by_kind
    from .train import summarize

    with open(Path(data_dir) / "meta.json") as f:
        robot = json.load(f)["robot"]
    t0 = time.perf_counter()
    bank = multipliers(data_dir, robot)
    solve_s = time.perf_counter() - t0
    fit = train_by_kind if by_kind else train
    net, hist = fit(bank["command"], bank["lam_g"], epochs=epochs, seed=seed,
                    meta={"robot": robot, "kind": "constraint multipliers", "data": str(data_dir),
                          "n_constraints": int(bank["lam_g"].shape[1]), "seeds": bank["seed"].tolist()})
    net.save(out_path)
    summary = {**summarize(hist, curves=False), "rows": len(bank["command"]), "resolve_seconds": solve_s,
               "out": out_path, "epochs": epochs, "seed": seed, "by_kind": by_kind}
    Path(out_path).with_suffix(".json").write_text(json.dumps(summary, indent=1) + "\n")
    return summary
