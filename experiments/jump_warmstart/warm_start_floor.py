"""How fast can a warm-started IPOPT solve be at best? The floor under the network-init speedup.

    python experiments/jump_warmstart/warm_start_floor.py [--commands 30] [--dataset-duals 150]

For fresh commands (the benchmark's seeds, 1,000,000 + i) it solves once from the network's guess,
then re-solves the same command starting from that solution: (a) the primal solution only, with the
benchmark's warm-start options; (b) the primal solution and its constraint multipliers, with IPOPT's
``warm_start_init_point``; (c) the network's primal guess with the multipliers of the dataset jump
whose command is nearest; (d) the network's primal guess with multipliers from a second network,
trained on the dataset jumps' multipliers (command -> multipliers, the same MLP and training as the
warm-start network); (e) the network's primal guess with other IPOPT warm-start options
(``TUNED``: a lower initial barrier, ``warm_start_init_point``, the adaptive barrier). Process CPU time, one thread. Writes ``warm_start_floor.json`` here.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
TUNED = {"ipopt.mu_init": 1e-5, "ipopt.mu_strategy": "adaptive"}  # on top of DUAL_WARM_START_OPTIONS


def _timed(solver, cmd, guess, lam_g=None):
    c0 = time.process_time()
    plan = solver.solve(cmd, guess=guess, lam_g0=lam_g)
    return {"ms": 1e3 * (time.process_time() - c0), "iterations": plan.iterations, "success": bool(plan.success)}, plan


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--commands", type=int, default=30)
    ap.add_argument("--dataset-duals", type=int, default=0,
                    help="dataset jumps whose multipliers are computed (0: all kept jumps)")
    ap.add_argument("--epochs", type=int, default=600, help="training epochs of the multiplier network")
    a = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    from tools.trajopt.solve import JumpSolver
    from tools.warmstart import evaluate as ev
    from tools.warmstart.encoding import time_steps
    from tools.warmstart.network import train
    from tools.warmstart.sampling import as_array, command_for_seed, from_array

    ev._init(str(HERE / "net.pt"), data_dir=str(HERE / "data"))
    W = ev._W
    primal = W["solver_warm"]
    dual = JumpSolver(W["model"], ipopt_options=ev.DUAL_WARM_START_OPTIONS, compiled=True)
    tuned = JumpSolver(W["model"], ipopt_options={**ev.DUAL_WARM_START_OPTIONS, **TUNED}, compiled=True)
    # multipliers of some dataset jumps (re-solved from their stored solution, so they match it)
    X, Y = W["nn_x"], W["nn_y"]
    size = len(X) if a.dataset_duals <= 0 else min(a.dataset_duals, len(X))
    pick = np.random.default_rng(0).choice(len(X), size=size, replace=False)
    bank_x, bank_lam = [], []
    for i in pick:
        cmd = from_array(X[i])
        plan = dual.solve(cmd, guess=W["layout"].decode(Y[i].copy(), time_steps(W["model"], cmd, dual.schedule)))
        if plan.success:
            bank_x.append(X[i])
            bank_lam.append(plan.lam_g)
    bank_x = np.array(bank_x)
    scale = X.std(axis=0) + 1e-9
    multiplier_net, hist = train(bank_x, np.array(bank_lam), epochs=a.epochs, seed=0)
    rows = []
    for seed in range(1_000_000, 1_000_000 + a.commands):
        cmd = command_for_seed(seed)
        guess = ev.network_plan(cmd)
        net, plan = _timed(primal, cmd, guess)
        row = {"seed": seed, "network_init": net}
        row["network_init_tuned_options"], _ = _timed(tuned, cmd, guess)
        if plan.success:
            lam = plan.lam_g
            row["from_solution_primal"], _ = _timed(primal, cmd, plan.trajectory)
            row["from_solution_primal_and_duals"], _ = _timed(dual, cmd, plan.trajectory, lam)
        j = int(np.argmin((((bank_x - as_array(cmd)) / scale) ** 2).sum(-1)))
        row["network_primal_nearest_duals"], _ = _timed(dual, cmd, guess, bank_lam[j])
        row["network_primal_predicted_duals"], _ = _timed(dual, cmd, guess, multiplier_net.predict(as_array(cmd)))
        rows.append(row)
        print(json.dumps({k: (v["iterations"], round(v["ms"])) if isinstance(v, dict) else v for k, v in row.items()}),
              flush=True)
    summary = {}
    for key in ("network_init", "network_init_tuned_options", "from_solution_primal", "from_solution_primal_and_duals", "network_primal_nearest_duals",
                "network_primal_predicted_duals"):
        vals = [r[key] for r in rows if key in r]
        summary[key] = {"n": len(vals), "mean_ms": float(np.mean([v["ms"] for v in vals])),
                        "median_ms": float(np.median([v["ms"] for v in vals])),
                        "mean_iterations": float(np.mean([v["iterations"] for v in vals])),
                        "success_rate": float(np.mean([v["success"] for v in vals]))}
    out = {"summary": summary, "rows": rows, "cpu_model": ev.cpu_model(), "dataset_duals": len(bank_lam),
           "multiplier_net_val_mse": float(min(hist["val_mse"])),
           "command": "python experiments/jump_warmstart/warm_start_floor.py " + " ".join(argv or [])}
    (HERE / "warm_start_floor.json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
