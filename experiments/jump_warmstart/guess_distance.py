"""How close must a warm start be for the 10x the issue asks? The network setup's cost against the
distance of its primal guess from the solution.

    python experiments/jump_warmstart/guess_distance.py [--flat 40] [--obstacle 20]

For validation commands (seeds 5,000,000 + i, never in a dataset nor in the benchmark) it solves once
as the benchmark's ``network`` setup does (network primal guess, multiplier network), takes the
converged plan as the solution ``x*``, and solves again from the guesses ``x* + alpha (x_net - x*)``
with the same predicted multipliers: alpha 1 is the network's guess, alpha 0 the exact solution,
and the guess's squared error scales with alpha². The heuristic setup solves the same commands in
the same process, so ``implied_speedup`` (mean times weighted as the benchmark's 417 flat / 83
obstacle commands, success rates taken equal) compares like with like. Process CPU time in this
process; every re-solve repeats a command just solved, so its data are warmer in the caches than in
the benchmark, which times blocks of different commands. Writes ``guess_distance.json`` here.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ALPHAS = (1.0, 0.7, 0.5, 0.3, 0.2, 0.1, 0.0)
FIRST_SEED = 5_000_000
BENCHMARK_MIX = {"flat": 417, "obstacle": 83}  # the benchmark's 500 commands (results.json, n_obstacle_commands)


def validation_commands(n_flat: int, n_obstacle: int):
    """The first ``n_flat`` flat and ``n_obstacle`` obstacle commands from seed 5,000,000 on."""
    from tools.warmstart.sampling import command_for_seed

    flat, obstacle, seed = [], [], FIRST_SEED
    while len(flat) < n_flat or len(obstacle) < n_obstacle:
        cmd = command_for_seed(seed)
        kind = obstacle if cmd.height > 0 else flat
        if len(kind) < (n_obstacle if cmd.height > 0 else n_flat):
            kind.append((seed, cmd))
        seed += 1
    return flat, obstacle


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--flat", type=int, default=40)
    ap.add_argument("--obstacle", type=int, default=20)
    ap.add_argument("--out", default=str(HERE / "guess_distance.json"))
    a = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from tools.warmstart import evaluate as ev
    from tools.warmstart.sampling import as_array

    ev._init(str(HERE / "net.pt"), 1, None, str(HERE / "duals.pt"))
    W = ev._W
    solver, layout = W["solver_dual"], W["layout"]
    report = {"script": "experiments/jump_warmstart/guess_distance.py", "cpu_model": ev.cpu_model(),
              "time_measure": "process CPU time, one thread, in this process", "alphas": list(ALPHAS)}
    for kind, cmds in zip(("flat", "obstacle"), validation_commands(a.flat, a.obstacle)):
        rows = {alpha: [] for alpha in ALPHAS}
        skipped, heuristic_ms = [], []
        for seed, cmd in cmds:
            c0 = time.process_time()
            W["solver"].solve(cmd)
            heuristic_ms.append(1e3 * (time.process_time() - c0))
            net_guess = ev.network_plan(cmd)
            solution = ev._network_solve(cmd, net_guess)
            if not solution.success:
                skipped.append(seed)
                continue
            x_net, x_sol = layout.encode(net_guess), layout.encode(solution.trajectory)
            lam_g = W["duals"].predict(as_array(cmd))
            for alpha in ALPHAS:
                guess = layout.decode(x_sol + alpha * (x_net - x_sol), net_guess.dt)
                c0 = time.process_time()
                plan = solver.solve(cmd, guess=guess, lam_g0=lam_g)
                rows[alpha].append({"seed": seed, "ms": 1e3 * (time.process_time() - c0),
                                    "iterations": plan.iterations, "success": bool(plan.success)})
        report[kind] = {"n": len(cmds), "not_converged_from_network": skipped,
                        "heuristic_mean_ms": float(np.mean(heuristic_ms)), "by_alpha": [
            {"alpha": alpha, "mean_ms": float(np.mean([r["ms"] for r in rs])),
             "median_ms": float(np.median([r["ms"] for r in rs])),
             "mean_iterations": float(np.mean([r["iterations"] for r in rs])),
             "iterations_histogram": np.bincount([r["iterations"] for r in rs]).tolist(),
             "converged": int(sum(r["success"] for r in rs))} for alpha, rs in rows.items()]}
        print(f"{kind:8s} heuristic: {report[kind]['heuristic_mean_ms']:6.1f} ms mean")
        for row in report[kind]["by_alpha"]:
            print(f"{kind:8s} alpha {row['alpha']:.1f}: {row['mean_iterations']:5.2f} iterations, "
                  f"{row['mean_ms']:6.1f} ms mean, {row['median_ms']:6.1f} ms median")
    total = sum(BENCHMARK_MIX.values())
    heuristic = sum(n * report[k]["heuristic_mean_ms"] for k, n in BENCHMARK_MIX.items()) / total
    report["implied_speedup"] = {"mix": BENCHMARK_MIX, "heuristic_mean_ms": heuristic, "by_alpha": [
        {"alpha": alpha, "mean_ms": m, "speedup": heuristic / m} for alpha, m in (
            (alpha, sum(n * report[k]["by_alpha"][i]["mean_ms"] for k, n in BENCHMARK_MIX.items()) / total)
            for i, alpha in enumerate(ALPHAS))]}
    for row in report["implied_speedup"]["by_alpha"]:
        print(f"mix      alpha {row['alpha']:.1f}: {row['mean_ms']:6.1f} ms mean, {row['speedup']:5.1f}x the heuristic")
    with open(a.out, "w") as f:
        json.dump(report, f, indent=1)
    print("wrote", a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
