"""Re-solve a dataset's commands from the warm-start network: one solution branch for the network.

Why: over an obstacle the jump NLP has many local optima. The dataset's solutions come from the
heuristic start, which lands in one of them more or less at random from command to command, so
the kept obstacle jumps of nearby commands often lie on different branches and the MLP (trained
with MSE) averages them into a guess that is near none. On 25 obstacle validation commands (seeds
5,000,000+) the network-started and the heuristic-started solves converged to different optima on
20 (RMS distance 0.5-2.5 in the network's standardized output units; under 0.02 on the five
obstacles below 1.7 cm and on every flat command).

``refine`` solves every command of ``data_dir`` again, started as the ``network`` setup of
``evaluate`` starts (the network's primal guess, the multiplier network's multipliers,
``DUAL_WARM_START_OPTIONS``; the heuristic reference in the cost: the same NLP), verifies each
converged plan with the same MuJoCo rollout and writes the rows to ``out_dir`` in the dataset's
shard format (``dataset.load`` reads it). The solutions then follow the branch the network already
predicts; a network trained on them fits them better, and so on. The heuristic-initialized setup
is not affected: it neither reads the dataset nor the network.
"""

from __future__ import annotations

import json
import os
import shutil

import numpy as np

from . import dataset

_W: dict = {}


def _init(net_path: str, duals_path: str | None, ipopt_options: dict | None = None) -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    from tools.trajopt.model import load
    from tools.trajopt.solve import JumpSolver

    from .encoding import Layout
    from .evaluate import DUAL_WARM_START_OPTIONS, WARM_START_OPTIONS
    from .network import load_net

    net = load_net(net_path)
    model = load(net.meta.get("robot", "mini_cheetah"))
    duals = load_net(duals_path) if duals_path else None
    options = DUAL_WARM_START_OPTIONS if duals is not None else WARM_START_OPTIONS
    options = {**options, **(ipopt_options or {})}
    solver = JumpSolver(model, ipopt_options=options, compiled=True)
    _W.update(net=net, duals=duals, model=model, solver=solver, layout=Layout(solver.schedule, model.n_joints))


def _row(args) -> dict:
    seed, command = args
    from tools.trajopt.simulate import rollout

    from .encoding import time_steps
    from .sampling import from_array

    model, solver, layout, net, duals = _W["model"], _W["solver"], _W["layout"], _W["net"], _W["duals"]
    x = np.asarray(command, dtype=np.float64)
    cmd = from_array(x)
    guess = layout.decode(net.predict(x), time_steps(model, cmd, solver.schedule))
    plan = solver.solve(cmd, guess=guess, lam_g0=None if duals is None else duals.predict(x))
    row = {"seed": int(seed), "command": x, "opt_success": plan.success, "status": plan.status,
           "iterations": plan.iterations, "solve_time": plan.solve_time, "sim_success": False, "reason": "",
           "traj": layout.encode(plan.trajectory)}
    if plan.success:
        res, _ = rollout(model, plan.trajectory, cmd)
        row["sim_success"], row["reason"] = res.success, "; ".join(res.reasons)
    return row


def refine(data_dir: str, net_path: str, out_dir: str, duals_path: str | None = None, workers: int = 2,
           chunk: int = 20, progress: bool = True, new_seeds: range | None = None,
           obstacle_fraction: float = 0.5, ipopt_options: dict | None = None, min_height: float = 0.0,
           resolve: bool = True) -> dict:
    """Every seed of ``data_dir`` (all attempted rows) solved from the network start into ``out_dir``.

    ``new_seeds``: also sample these seeds' commands (``sampling.command_for_seed`` with
    ``obstacle_fraction``; seeds of no run of ``data_dir``) and solve them the same way: new data
    at the cost of network-started solves. ``ipopt_options`` override the setup's IPOPT options
    (to redo a round made with earlier ones; recorded in ``meta.json``). ``min_height``: the new
    seeds' obstacles are at least this high (``sampling.command_for_seed``). ``resolve=False``
    copies ``data_dir``'s rows as they are and solves only the new seeds. Resumable: seeds already in ``out_dir`` are skipped.
    ``out_dir/meta.json`` is ``data_dir``'s (plus the new run, marked ``"start": "network"``) with
    ``refined_from`` (the network, the multiplier network and the source dataset)."""

    from .sampling import as_array, command_for_seed

    if os.path.abspath(data_dir) == os.path.abspath(out_dir):
        raise ValueError("refine: out_dir must differ from data_dir (the source rows are read while writing)")
    src = dataset.load(data_dir, kept_only=False)
    with open(os.path.join(data_dir, "meta.json")) as f:
        meta = json.load(f)
    pairs = [(int(s), c) for s, c in zip(src["seed"], src["command"])]
    if new_seeds is not None and len(new_seeds):
        run = {"first_seed": new_seeds.start, "last_seed": new_seeds.stop - 1, "obstacle_fraction": obstacle_fraction,
               "start": "network"}
        if min_height:
            run["min_height"] = min_height
        clash = [r for r in meta.get("runs", []) if r != run
                 and r["first_seed"] <= run["last_seed"] and run["first_seed"] <= r["last_seed"]]
        if clash:
            raise ValueError(f"refine: new seeds {run['first_seed']}..{run['last_seed']} overlap the run {clash[0]} of {data_dir}")
        if run not in meta.setdefault("runs", []):
            meta["runs"].append(run)
        pairs += [(s, as_array(command_for_seed(s, obstacle_fraction, min_height))) for s in new_seeds]
    os.makedirs(out_dir, exist_ok=True)
    if not resolve:  # the source rows as they are
        copy_dataset(data_dir, out_dir)
        pairs = pairs[len(src["seed"]):]
    meta["refined_from"] = {"data": str(data_dir), "net": str(net_path), "duals": None if duals_path is None else str(duals_path),
                            "ipopt_options": ipopt_options or {}, **({} if resolve else {"resolved": "new seeds only"})}
    with open(os.path.join(out_dir, "meta.json"), "w") as f:
        json.dump(meta, f)
    done = dataset.done_seeds(out_dir)
    todo = [(s, c) for s, c in pairs if s not in done]
    return dataset.solve_into_shards(out_dir, todo, _row, _init, (net_path, duals_path, ipopt_options), workers, chunk,
                                     progress, "refine", skipped=len(pairs) - len(todo))


def copy_dataset(src: str, dst: str) -> None:
    """A plain copy of a dataset directory (shards and meta.json)."""
    os.makedirs(dst, exist_ok=True)
    for name in os.listdir(src):
        if name.startswith("shard_") or name == "meta.json":
            shutil.copy2(os.path.join(src, name), os.path.join(dst, name))
