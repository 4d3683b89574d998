"""Jump dataset: sample commands, optimize them, verify each plan in MuJoCo, keep what succeeds.

Work is split by seed (``sampling.command_for_seed``). Results are written in shards
``DIR/shard_<first>_<last>.npz``, one per chunk of seeds, each holding every attempted seed (with
its command, optimizer status, solve time, simulation verdict and, where the optimizer converged,
the encoded trajectory). A rerun skips the seeds already in a shard, so an interrupted run resumes
where it stopped. ``load`` returns the kept rows (optimizer converged and the simulated jump
succeeded) by default.
"""

from __future__ import annotations

import glob
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from .encoding import Layout
from .sampling import as_array, command_for_seed

_WORKER: dict = {}


def _init_worker(robot: str, threads: int, obstacle_fraction: float = 0.5) -> None:
    os.environ.setdefault("OMP_NUM_THREADS", str(threads))
    import torch

    torch.set_num_threads(threads)
    from tools.trajopt.model import load
    from tools.trajopt.solve import JumpSolver

    model = load(robot)
    solver = JumpSolver(model)
    _WORKER.update(model=model, solver=solver, layout=Layout(solver.schedule, model.n_joints),
                   obstacle_fraction=obstacle_fraction)


def _run_seed(seed: int) -> dict:
    from tools.trajopt.simulate import rollout

    model, solver, layout = _WORKER["model"], _WORKER["solver"], _WORKER["layout"]
    cmd = command_for_seed(seed, _WORKER["obstacle_fraction"])
    plan = solver.solve(cmd)
    row = {"seed": seed, "command": as_array(cmd), "opt_success": plan.success, "status": plan.status,
           "iterations": plan.iterations, "solve_time": plan.solve_time, "sim_success": False, "reason": "",
           "traj": layout.encode(plan.trajectory)}
    if plan.success:
        res, _ = rollout(model, plan.trajectory, cmd)
        row["sim_success"], row["reason"] = res.success, "; ".join(res.reasons)
    return row


def _verify_row(args):
    from tools.trajopt.schedule import Schedule
    from tools.trajopt.simulate import rollout

    from .encoding import time_steps
    from .sampling import from_array

    command, traj = args
    model, layout = _WORKER["model"], _WORKER["layout"]
    cmd = from_array(command)
    res, _ = rollout(model, layout.decode(traj.astype(np.float64), time_steps(model, cmd, Schedule())), cmd)
    return res.success, "; ".join(res.reasons)


def reverify(out_dir: str, robot: str = "mini_cheetah", workers: int = 2, progress: bool = True) -> dict:
    """Re-run the simulated success check on every converged plan of ``out_dir`` with the current
    ``tools.trajopt.simulate.rollout`` and rewrite the shards' verdicts (the plans stay)."""
    from tqdm import tqdm

    files = sorted(glob.glob(os.path.join(out_dir, "shard_*.npz")))
    total = 0
    for f in files:
        with np.load(f) as z:
            total += int(z["opt_success"].sum())
    bar = tqdm(total=total, desc="re-verify", unit="plan", disable=not progress)
    kept = 0
    with ProcessPoolExecutor(max_workers=workers, initializer=_init_worker, initargs=(robot, 1)) as pool:
        for f in files:
            with np.load(f) as z:
                data = {k: z[k] for k in z.files}
            idx = np.flatnonzero(data["opt_success"])
            sim = np.zeros(len(data["seed"]), bool)
            reason = np.array([""] * len(data["seed"]), dtype=object)
            for i, (ok, why) in zip(idx, pool.map(_verify_row, [(data["command"][i], data["traj"][i]) for i in idx])):
                sim[i], reason[i] = ok, why
                bar.update(1)
            data["sim_success"], data["reason"] = sim, reason.astype(str)
            kept += int(sim.sum())
            tmp = f + ".tmp.npz"
            np.savez_compressed(tmp, **data)
            os.replace(tmp, f)
    bar.close()
    return {"plans": total, "kept": kept}


def done_seeds(out_dir: str) -> set[int]:
    seeds: set[int] = set()
    for f in glob.glob(os.path.join(out_dir, "shard_*.npz")):
        with np.load(f) as z:
            seeds.update(int(s) for s in z["seed"])
    return seeds


def _write_shard(out_dir: str, rows: list[dict]) -> str:
    rows = sorted(rows, key=lambda r: r["seed"])
    path = os.path.join(out_dir, f"shard_{rows[0]['seed']:06d}_{rows[-1]['seed']:06d}.npz")
    tmp = path + ".tmp.npz"
    np.savez_compressed(
        tmp, seed=np.array([r["seed"] for r in rows]), command=np.stack([r["command"] for r in rows]),
        opt_success=np.array([r["opt_success"] for r in rows]), sim_success=np.array([r["sim_success"] for r in rows]),
        status=np.array([r["status"] for r in rows]), reason=np.array([r["reason"] for r in rows]),
        iterations=np.array([r["iterations"] for r in rows]), solve_time=np.array([r["solve_time"] for r in rows]),
        traj=np.stack([r["traj"] for r in rows]).astype(np.float32))
    os.replace(tmp, path)  # a shard appears whole or not at all, so a killed run never leaves half a shard
    return path


def generate(out_dir: str, seeds: range, robot: str = "mini_cheetah", workers: int = 2, chunk: int = 20,
             threads: int = 1, progress: bool = True, obstacle_fraction: float = 0.5) -> dict:
    """Optimize and verify every seed of ``seeds`` not already in ``out_dir``; returns counts.

    ``obstacle_fraction`` is the share of commands with an obstacle (``sampling.command_for_seed``);
    a seed's command depends on it, so extra runs with another fraction take seeds of their own.
    Each run's seed range and fraction are appended to ``meta.json`` (``runs``)."""
    if not 0.0 <= obstacle_fraction <= 1.0:
        raise ValueError(f"generate: obstacle_fraction={obstacle_fraction}; expected a share in [0, 1]")
    os.makedirs(out_dir, exist_ok=True)
    meta_path = os.path.join(out_dir, "meta.json")
    meta = {"robot": robot, "runs": []}
    if os.path.exists(meta_path):
        with open(meta_path) as f:
            old = json.load(f)
        if old.get("robot") != robot:
            raise ValueError(f"{meta_path}: dataset of robot {old.get('robot')!r}, asked to extend it with {robot!r}")
        meta["runs"] = old.get("runs", [])
    run = {"first_seed": seeds.start, "last_seed": seeds.stop - 1, "obstacle_fraction": obstacle_fraction}
    clash = [r for r in meta["runs"] if r["obstacle_fraction"] != obstacle_fraction
             and r["first_seed"] <= run["last_seed"] and run["first_seed"] <= r["last_seed"]]
    if clash:
        raise ValueError(f"{meta_path}: seeds {run['first_seed']}..{run['last_seed']} were generated before with "
                         f"obstacle_fraction={clash[0]['obstacle_fraction']}; take other seeds for {obstacle_fraction}")
    if run not in meta["runs"]:
        meta["runs"].append(run)
    with open(meta_path, "w") as f:
        json.dump(meta, f)
    todo = [s for s in seeds if s not in done_seeds(out_dir)]
    return solve_into_shards(out_dir, todo, _run_seed, _init_worker, (robot, threads, obstacle_fraction), workers,
                             chunk, progress, f"jumps ({robot})", skipped=len(seeds) - len(todo))


def solve_into_shards(out_dir: str, todo: list, solve_one, init, initargs: tuple, workers: int, chunk: int,
                      progress: bool, desc: str, skipped: int = 0) -> dict:
    """Run ``solve_one`` over ``todo`` in ``workers`` processes (each set up by ``init(*initargs)``),
    writing its rows to shards of ``chunk`` as they come (so an interrupted run resumes), with a
    progress bar; returns the counts (attempted, converged, kept, skipped, seconds)."""
    from tqdm import tqdm

    counts = {"attempted": 0, "opt_success": 0, "kept": 0, "skipped": skipped}
    t0 = time.perf_counter()
    buffer: list[dict] = []
    bar = tqdm(total=len(todo), disable=not progress, desc=desc, unit="cmd", smoothing=0.05)
    with ProcessPoolExecutor(max_workers=workers, initializer=init, initargs=initargs) as pool:
        for row in pool.map(solve_one, todo, chunksize=1):
            buffer.append(row)
            counts["attempted"] += 1
            counts["opt_success"] += int(row["opt_success"])
            counts["kept"] += int(row["opt_success"] and row["sim_success"])
            bar.update(1)
            bar.set_postfix(opt=counts["opt_success"], kept=counts["kept"])
            if len(buffer) >= chunk:
                _write_shard(out_dir, buffer)
                buffer = []
    if buffer:
        _write_shard(out_dir, buffer)
    bar.close()
    counts["seconds"] = time.perf_counter() - t0
    return counts


def load(out_dir: str, kept_only: bool = True) -> dict[str, np.ndarray]:
    """Concatenate the shards of ``out_dir`` (sorted by seed); ``kept_only`` keeps converged and verified rows."""
    files = sorted(glob.glob(os.path.join(out_dir, "shard_*.npz")))
    if not files:
        raise FileNotFoundError(f"{out_dir}: no shard_*.npz (run python -m tools.warmstart generate out={out_dir})")
    parts: dict[str, list] = {}
    for f in files:
        with np.load(f) as z:
            for k in z.files:
                parts.setdefault(k, []).append(z[k])
    data = {k: np.concatenate(v) for k, v in parts.items()}
    order = np.argsort(data["seed"])
    data = {k: v[order] for k, v in data.items()}
    if kept_only:
        keep = data["opt_success"] & data["sim_success"]
        data = {k: v[keep] for k, v in data.items()}
    return data
