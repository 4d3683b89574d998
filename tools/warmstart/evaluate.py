"""The four setups of the warm-start comparison, on freshly sampled commands.

* ``heuristic``: the optimizer initialized (and referenced) by ``tools.trajopt.heuristic``;
* ``network``: the heuristic reference, initial guess from the network; with a multiplier network
  (``duals``), its constraint multipliers too (``DUAL_WARM_START_OPTIONS``);
* ``network_primal`` (optional): ``network`` with the primal guess only (what the multipliers add);
* ``tracking``: the network output is both the initial guess and the reference of the cost (stay
  near it while meeting every constraint);
* ``direct``: the network output used as the plan, no optimization.

Times are per command, of everything a setup does to produce a plan (heuristic or network
evaluation, decoding, setting the problem's parameters, IPOPT), with the transcription and IPOPT's
NLP built once beforehand (an untimed warm-up solve per worker). The table's time is the worker's
process CPU time (single-threaded, so it is the wall time on an idle core); wall-clock times are
kept beside it (``*_wall_*``), but on a shared, loaded machine they mostly measure the load. Each
worker takes a block of commands (a chunk's share), and the setups plan the block one after the
other, each back to back over the block; the simulated verdicts come after the timed part
(``_block``). The network setups
run IPOPT with ``WARM_START_OPTIONS``. A plan counts as a jump success when the optimizer converged (always, for
``direct``) and the MuJoCo tracking rollout (``tools.trajopt.simulate.rollout``) lands it. Expected
time per successful jump = mean time / (optimization success rate x jump success rate among the
converged plans); speedup = the heuristic's expected time over the setup's.

Commands are seeds ``first .. first + count - 1`` of ``sampling.command_for_seed``: sampled from the
command ranges, disjoint from the dataset's seeds, never drawn from the dataset. Results are saved
per setup and chunk of commands, so a rerun resumes.
"""

from __future__ import annotations

import glob
import json
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

SETUPS = ("heuristic", "network", "tracking", "direct")
LABELS = {"heuristic": "heuristic-initialized optimization", "network": "network-initialized optimization",
          "tracking": "network-initialized tracking optimization", "direct": "network output used directly",
          "nearest": "nearest-dataset-solution-initialized optimization",
          "network_primal": "network-initialized optimization, primal guess only"}
# ``nearest`` (optional, not one of the table's four): the initial guess is the dataset's kept
# solution whose command is nearest (standardized Euclidean) to the sampled one; a baseline that
# shows what the network adds over looking solutions up.
CHUNK = 25
# IPOPT settings for a solve that starts from a good guess (the network's): a small initial barrier
# parameter and bound push, so the first iterate stays at the guess instead of being pushed to the
# interior (monotone barrier: with a small mu_init the adaptive update gains nothing), and bound
# multipliers started at mu / slack instead of 1: a guess near the optimum has most inequalities
# inactive, where multipliers of 1 are a large dual infeasibility that IPOPT would first have to
# remove (with them even the exact solution as the start took 5.6 iterations; with mu-based ones a
# network guess takes a median of 2-3). The heuristic setup keeps the default settings of
# ``tools.trajopt.solve``, which suit its far-off guess.
# MUMPS without its scaling and maximum-transversal permutation: near the optimum the KKT matrices
# need neither, and computing them costs ~3 ms a solve (flat network starts: 29.2 -> 25.9 ms, the
# same iterations and plans to 1e-13, 20 validation commands, seeds 5,000,000+; obstacle network
# starts unchanged, 30 commands). Not for the heuristic setup: from its far-off guess the unscaled
# factorizations took twice as long (891 -> 1600 ms on 10 obstacle commands, same iterations).
# Slacks of the inequality constraints start at least 1e-3 inside their bounds (IPOPT's default, which
# the heuristic setup keeps, is 1e-2): a network guess over an obstacle violates some inequalities
# (feet through the box by up to 0.15 m, on the worst validation guesses), and with their slacks
# put 1e-6 (1e-9 with the multipliers) from the bound the first steps were cut to 1e-8 of the Newton
# step by the fraction-to-the-boundary rule for up to 14 iterations, sometimes ending in restoration.
# On the 40 obstacle validation commands (seeds 5,000,000+) it was chosen on, 18.1 -> 12.6 mean
# iterations with the multipliers, 19.7 -> 15.9 with the primal guess only; on two other sets of 40,
# 14.6 -> 12.7 and 18.3 -> 19.1: a small gain. Flat commands: 2.1 -> 2.0 iterations (40 commands).
# The variables keep the push of 1e-6.
WARM_START_OPTIONS = {"ipopt.mu_init": 1e-6, "ipopt.mu_strategy": "monotone", "ipopt.bound_mult_init_method": "mu-based",
                      "ipopt.bound_push": 1e-6, "ipopt.bound_frac": 1e-6,
                      "ipopt.slack_bound_push": 1e-3, "ipopt.slack_bound_frac": 1e-3,
                      "ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0}
# With the guess's own constraint multipliers too (``JumpSolver.solve(lam_g0=...)``): IPOPT starts
# from the given primal-dual point and pushes the variables and multipliers (almost) nowhere, the
# slacks 1e-3 into their bounds (see above).
DUAL_WARM_START_OPTIONS = {**WARM_START_OPTIONS, "ipopt.warm_start_init_point": "yes",
                           **{f"ipopt.warm_start_{k}": 1e-9 for k in ("bound_push", "mult_bound_push", "bound_frac")},
                           **{f"ipopt.warm_start_{k}": 1e-3 for k in ("slack_bound_push", "slack_bound_frac")}}
WARMUP_SEED = 999_999  # one untimed solve per worker and solver builds IPOPT's NLP before the timed ones

_W: dict = {}


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _init(net_path: str, threads: int = 1, data_dir: str | None = None, duals_path: str | None = None) -> None:
    os.environ["OMP_NUM_THREADS"] = str(threads)
    import torch

    torch.set_num_threads(threads)
    from tools.trajopt.model import load
    from tools.trajopt.solve import JumpSolver

    from .encoding import Layout
    from .network import load_net
    from .sampling import command_for_seed

    net = load_net(net_path)
    model = load(net.meta.get("robot", "mini_cheetah"))
    # compiled NLP functions (the same NLP and iterates, faster evaluations; interpreted without a C compiler)
    solver = JumpSolver(model, compiled=True)
    warm = JumpSolver(model, ipopt_options=WARM_START_OPTIONS, compiled=True)
    _W.update(net=net, model=model, solver=solver, solver_warm=warm, layout=Layout(solver.schedule, model.n_joints),
              duals=None)
    if duals_path:
        duals = load_net(duals_path)
        if duals.meta.get("n_constraints") != solver.problem.opti.ng:
            raise ValueError(f"{duals_path}: multipliers of {duals.meta.get('n_constraints')} constraints, the problem has "
                             f"{solver.problem.opti.ng}; retrain it (python -m tools.warmstart duals)")
        _W.update(duals=duals, solver_dual=JumpSolver(model, ipopt_options=DUAL_WARM_START_OPTIONS, compiled=True))
    if data_dir:
        from . import dataset

        data = dataset.load(data_dir)
        _W.update(nn_x=data["command"].astype(np.float64), nn_y=data["traj"].astype(np.float64))
    cmd = command_for_seed(WARMUP_SEED)
    solver.solve(cmd)
    warm.solve(cmd, guess=network_plan(cmd))
    if _W["duals"] is not None:
        _network_solve(cmd, network_plan(cmd))


def _network_solve(cmd, guess):
    """The ``network`` setup's solve: with the multiplier network's multipliers when there is one."""
    if _W["duals"] is None:
        return _W["solver_warm"].solve(cmd, guess=guess)
    from .sampling import as_array

    return _W["solver_dual"].solve(cmd, guess=guess, lam_g0=_W["duals"].predict(as_array(cmd)))


def network_plan(cmd):
    """Network output decoded into a Trajectory on the command's time steps (what ``direct`` times)."""
    from .encoding import time_steps
    from .sampling import as_array

    vec = _W["net"].predict(as_array(cmd))
    return _W["layout"].decode(vec, time_steps(_W["model"], cmd, _W["solver"].schedule))


def _plan(setup: str, seed: int) -> dict:
    """One setup's plan for one command, timed: everything the setup does, nothing after it."""
    from .sampling import command_for_seed

    cmd = command_for_seed(seed)
    solver, model = _W["solver"], _W["model"]
    c0 = time.process_time()
    t0 = time.perf_counter()
    if setup == "heuristic":
        plan = solver.solve(cmd)
    elif setup == "network":
        plan = _network_solve(cmd, network_plan(cmd))
    elif setup in ("network_primal", "tracking"):
        guess = network_plan(cmd)
        plan = _W["solver_warm"].solve(cmd, guess=guess, reference=guess if setup == "tracking" else None)
    elif setup == "direct":
        traj = network_plan(cmd)
    elif setup == "nearest":
        from .encoding import time_steps
        from .sampling import as_array

        x = _W["nn_x"]
        scale = x.std(axis=0) + 1e-9
        i = int(np.argmin((((x - as_array(cmd)) / scale) ** 2).sum(-1)))
        guess = _W["layout"].decode(_W["nn_y"][i].copy(), time_steps(model, cmd, solver.schedule))
        plan = _W["solver_warm"].solve(cmd, guess=guess)
    else:
        raise ValueError(f"evaluate: unknown setup {setup!r}; known {SETUPS}")
    seconds = time.perf_counter() - t0
    cpu_seconds = time.process_time() - c0
    if setup == "direct":
        ok, status, iters = True, "direct", 0
    else:
        traj, ok, status, iters = plan.trajectory, plan.success, plan.status, plan.iterations
    return {"seed": seed, "seconds": seconds, "cpu_seconds": cpu_seconds, "opt_success": ok, "status": status,
            "iterations": iters, "compiled": bool(solver.compiled and _W["solver_warm"].compiled),
            "duals": setup == "network" and _W["duals"] is not None, "trajectory": traj}


def _verify(row: dict) -> dict:
    """The simulated verdict of a timed plan (``_plan``'s row, its trajectory dropped)."""
    from tools.trajopt.simulate import rollout

    from .sampling import command_for_seed

    traj = row.pop("trajectory")
    jump_ok, reason = False, ""
    if row["opt_success"]:
        res, _ = rollout(_W["model"], traj, command_for_seed(row["seed"]))
        jump_ok, reason = res.success, "; ".join(res.reasons)
    return {**row, "jump_success": jump_ok, "reason": reason}


def _block(args) -> list[list[dict]]:
    """Every setup on a block of commands in one worker: each setup plans the whole block back to
    back (timed), as a planner serving a stream of commands would, and the rollouts that judge the
    plans come after the timing. Interleaving the setups per command, with a rollout after every
    solve, left each solve's code and data cold in the caches: on 40 flat + 20 obstacle validation
    commands that added 25% to a flat network start (13.3 -> 16.6 ms) and 12% to a flat heuristic
    one (60.7 -> 68.1 ms). The setups alternate
    block by block, so they still see the same load. Returns one row list per setup."""
    setups, seeds = args
    timed = [[_plan(setup, seed) for seed in seeds] for setup in setups]
    return [[_verify(row) for row in rows] for rows in timed]


def time_direct(net_path: str, repeats: int = 2000, seed: int = 123) -> dict:
    """Median / p90 wall time of network forward + decode for one command, in this process, ms."""
    _init(net_path)
    from .sampling import command_for_seed

    cmds = [command_for_seed(seed + i) for i in range(50)]
    for c in cmds:
        network_plan(c)  # warm-up
    times = []
    for i in range(repeats):
        c = cmds[i % len(cmds)]
        t0 = time.perf_counter()
        network_plan(c)
        times.append(time.perf_counter() - t0)
    t = np.array(times) * 1e3
    return {"median_ms": float(np.median(t)), "p90_ms": float(np.percentile(t, 90)), "repeats": repeats}


def _chunk_path(out_dir, setup, start):
    return os.path.join(out_dir, f"{setup}_{start:07d}.json")


def run_setups(net_path: str, out_dir: str, setups, seeds: list[int], workers: int = 2, progress: bool = True,
               data_dir: str | None = None, duals_path: str | None = None):
    """Run ``setups`` on ``seeds`` in blocks (``_block``); one result file per setup and chunk."""
    from tqdm import tqdm

    todo = [s for s in range(0, len(seeds), CHUNK)
            if not all(os.path.exists(_chunk_path(out_dir, st, seeds[s])) for st in setups)]
    if not todo:
        return
    bar = tqdm(total=sum(len(seeds[s:s + CHUNK]) for s in todo), desc="+".join(setups), unit="cmd",
               disable=not progress)
    with ProcessPoolExecutor(max_workers=workers, initializer=_init, initargs=(net_path, 1, data_dir, duals_path)) as pool:
        for s in todo:
            chunk = seeds[s:s + CHUNK]
            rows: dict[str, list] = {st: [] for st in setups}
            size = -(-len(chunk) // workers)  # one block per worker and chunk
            blocks = [chunk[b:b + size] for b in range(0, len(chunk), size)]
            for block, per_setup in zip(blocks, pool.map(_block, [(tuple(setups), b) for b in blocks])):
                for st, block_rows in zip(setups, per_setup):
                    rows[st] += block_rows
                bar.update(len(block))
            for st in setups:
                tmp = _chunk_path(out_dir, st, seeds[s]) + ".tmp"
                with open(tmp, "w") as f:
                    json.dump(rows[st], f)
                os.replace(tmp, _chunk_path(out_dir, st, seeds[s]))
    bar.close()


def summarize(out_dir: str, seeds: list[int], setups=SETUPS, direct_timing: dict | None = None) -> list[dict]:
    rows_by = {}
    for setup in setups:
        rows = []
        # digits after the name: "network_*" would also match the network_primal files
        for f in sorted(glob.glob(os.path.join(out_dir, f"{setup}_[0-9]*.json"))):
            with open(f) as fh:
                rows += json.load(fh)
        wanted = set(seeds)
        rows_by[setup] = [r for r in rows if r["seed"] in wanted]
    cpu = cpu_model()
    results = []
    for setup in setups:
        rows = rows_by[setup]
        if not rows:
            continue
        wall = np.array([r["seconds"] for r in rows]) * 1e3
        ms = np.array([r["cpu_seconds"] for r in rows]) * 1e3
        opt = np.array([r["opt_success"] for r in rows])
        jump = np.array([r["jump_success"] for r in rows])
        opt_rate = float(opt.mean())
        jump_rate = float(jump[opt].mean()) if opt.any() else 0.0
        # no successful jump at all: the expected time is unbounded (None in the JSON)
        expected = float(ms.mean() / (opt_rate * jump_rate)) if opt_rate * jump_rate > 0 else None
        from .sampling import command_for_seed

        obstacle = np.array([command_for_seed(r["seed"]).has_obstacle for r in rows])
        by_kind = {f"jump_success_rate_all_{k}_commands": float(jump[sel].mean()) if sel.any() else None
                   for k, sel in (("flat", ~obstacle), ("obstacle", obstacle))}
        for k, sel in (("flat", ~obstacle), ("obstacle", obstacle)):  # the README's per-kind table
            if not sel.any():
                continue
            o, j = opt[sel], jump[sel]
            rate = float(o.mean()) * (float(j[o].mean()) if o.any() else 0.0)
            by_kind[f"{k}_commands"] = {"n": int(sel.sum()), "mean_solve_ms": float(ms[sel].mean()),
                                        "opt_success_rate": float(o.mean()),
                                        "jump_success_rate": float(j[o].mean()) if o.any() else None,
                                        "expected_ms_per_success": float(ms[sel].mean() / rate) if rate > 0 else None,
                                        "mean_iterations": float(np.mean([r["iterations"] for r, s_ in zip(rows, sel) if s_]))}
        results.append({"setup": LABELS[setup], "mean_solve_ms": float(ms.mean()), "std_solve_ms": float(ms.std()),
                        "jump_success_rate": jump_rate, "opt_success_rate": opt_rate,
                        "expected_ms_per_success": expected, "speedup": None, "median_solve_ms": float(np.median(ms)),
                        "time_measure": "process CPU time per command (one thread; the wall time of an idle core)",
                        "mean_wall_ms": float(wall.mean()), "std_wall_ms": float(wall.std()),
                        "median_wall_ms": float(np.median(wall)),
                        "expected_wall_ms_per_success": (float(wall.mean() / (opt_rate * jump_rate))
                                                         if opt_rate * jump_rate > 0 else None),
                        "mean_iterations": float(np.mean([r["iterations"] for r in rows])),
                        "median_iterations": float(np.median([r["iterations"] for r in rows])),
                        "n_commands": len(rows), "n_obstacle_commands": int(obstacle.sum()),
                        "compiled_nlp_functions": all(r.get("compiled", False) for r in rows),
                        "predicted_multipliers": all(r.get("duals", False) for r in rows),
                        "jump_success_rate_all_commands": float(jump.mean()), **by_kind, "cpu_model": cpu})
    base = next((r for r in results if r["setup"] == LABELS["heuristic"]), None)
    for r in results:
        if base is not None and base["expected_ms_per_success"] and r["expected_ms_per_success"]:
            r["speedup"] = base["expected_ms_per_success"] / r["expected_ms_per_success"]
            r["speedup_wall"] = base["expected_wall_ms_per_success"] / r["expected_wall_ms_per_success"]
        if r["setup"] == LABELS["direct"] and direct_timing:
            r["forward_decode_median_ms"] = direct_timing["median_ms"]
            r["forward_decode_p90_ms"] = direct_timing["p90_ms"]
    return results


def table_md(results: list[dict]) -> str:
    lines = ["| setup | mean solve time (ms) | jump success | optimization success | expected time per successful jump (ms) |",
             "|---|---|---|---|---|"]
    for r in results:
        exp = r["expected_ms_per_success"]
        sp = f" ({r['speedup']:.1f}x)" if r["speedup"] is not None and r["setup"] != LABELS["heuristic"] else ""
        mean = f"{r['mean_solve_ms']:.3g}" if r["mean_solve_ms"] < 10 else f"{r['mean_solve_ms']:.0f}"
        e = "unbounded (no success)" if exp is None else (f"{exp:.3g}" if exp < 10 else f"{exp:.0f}")
        lines.append(f"| {r['setup']} | {mean} ± {r['std_solve_ms']:.3g} | {100 * r['jump_success_rate']:.1f}% | "
                     f"{100 * r['opt_success_rate']:.1f}% | {e}{sp} |")
    return "\n".join(lines) + "\n"


def kind_table_md(results: list[dict]) -> str:
    """Per command kind: CPU ms a solve; jump success of the converged plans; expected ms per success."""
    def cell(d):
        if not d:
            return "-"
        j = "-" if d["jump_success_rate"] is None else f"{100 * d['jump_success_rate']:.1f}%"
        e = d["expected_ms_per_success"]
        e = "unbounded" if e is None else (f"{e:.3g}" if e < 10 else f"{e:.0f}")
        ms = f"{d['mean_solve_ms']:.2g}" if d["mean_solve_ms"] < 10 else f"{d['mean_solve_ms']:.0f}"
        return f"{ms}; {j}; {e}"

    n = {k: next((r[f"{k}_commands"]["n"] for r in results if f"{k}_commands" in r), 0) for k in ("flat", "obstacle")}
    lines = ["| per command kind (CPU ms a solve; jump success of the converged plans; expected ms per success) | "
             f"flat ({n['flat']}) | obstacle ({n['obstacle']}) |", "|---|---|---|"]
    for r in results:
        lines.append(f"| {r['setup']} | {cell(r.get('flat_commands'))} | {cell(r.get('obstacle_commands'))} |")
    return "\n".join(lines) + "\n"


def evaluate(net_path: str, out_dir: str, count: int = 500, first: int = 1_000_000, workers: int = 2,
             setups=SETUPS, data_dir: str | None = None, duals_path: str | None = None) -> list[dict]:
    os.makedirs(out_dir, exist_ok=True)
    seeds = list(range(first, first + count))
    if "nearest" in setups and not data_dir:
        raise ValueError("evaluate: setup 'nearest' needs data_dir (the dataset the network was trained on)")
    run_setups(net_path, out_dir, setups, seeds, workers=workers, data_dir=data_dir if "nearest" in setups else None,
               duals_path=duals_path)
    timing = time_direct(net_path) if "direct" in setups else None
    results = summarize(out_dir, seeds, setups, timing)
    with open(os.path.join(out_dir, "results.json"), "w") as f:
        json.dump(results, f, indent=2)
    with open(os.path.join(out_dir, "table.md"), "w") as f:
        f.write(f"CPU: {cpu_model()}; {count} sampled commands per setup (seeds {first}..{first + count - 1})\n\n")
        f.write(table_md(results))
        f.write("\n" + kind_table_md(results))
    print(table_md(results))
    print(kind_table_md(results))
    return results
