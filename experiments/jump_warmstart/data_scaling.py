"""How much data would the 10x take? The warm-start network's held-out error against its amount of
training data, per command kind.

    python experiments/jump_warmstart/data_scaling.py [--fractions 1,0.5,0.25] [--epochs 2000] [--workers 2]

It trains the benchmark's network (``tools.warmstart.network.train``, the settings of
``python -m tools.warmstart train``) on the last refinement round's dataset (``data_refined/``, as
``net.pt``) with a share of one kind's training rows left out (``row_repeats`` 0; the other kind's
rows all kept), and measures the squared error (standardized units, as the training loss) on the
same held-out 10% as ``net.pt``'s, separately for flat and obstacle rows. The rows left out are
drawn with a fixed seed, and every smaller share is a subset of the larger ones. A power law
``error = a * n^-b`` through the points gives the exponent ``b`` for each kind.

``guess_distance.json`` says how the network setup's IPOPT iterations fall with a guess's squared
error scaled by alpha²; with ``b``, the training rows that would bring a kind's error down by that
factor are ``n * (1 / alpha²)^(1 / b)``. Writes ``data_scaling.json`` here.
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DATA = HERE / "data_refined"
DROP_SEED = 1


def _rows():
    from tools.warmstart import dataset
    from tools.warmstart.network import is_obstacle

    d = dataset.load(str(DATA))
    x, y = d["command"].astype(np.float64), d["traj"].astype(np.float64)
    return x, y, is_obstacle(x)


def _train(args) -> dict:
    kind, fraction, epochs = args
    os.environ["OMP_NUM_THREADS"] = "1"
    import torch

    torch.set_num_threads(1)
    from tools.warmstart.network import train

    x, y, obstacle = _rows()
    of_kind = obstacle if kind == "obstacle" else ~obstacle
    # one uniform draw per row: a share f keeps the rows below f, so smaller shares are subsets
    left_out = of_kind & (np.random.default_rng(DROP_SEED).random(len(x)) >= fraction)
    net, hist = train(x, y, epochs=epochs, row_repeats=np.where(left_out, 0, 1), meta={"robot": "mini_cheetah"})
    val = np.array(hist["val_rows"])
    err = ((net.y_norm.normalize(net.predict(x[val])) - net.y_norm.normalize(y[val])) ** 2).mean(1)
    train_rows = np.ones(len(x), bool)
    train_rows[val] = False
    return {"kind_reduced": kind, "fraction": fraction,
            "train_rows": {"flat": int((train_rows & ~obstacle & ~left_out).sum()),
                           "obstacle": int((train_rows & obstacle & ~left_out).sum())},
            "val_rows": {"flat": int((~obstacle[val]).sum()), "obstacle": int(obstacle[val].sum())},
            "val_mse": {"flat": float(err[~obstacle[val]].mean()), "obstacle": float(err[obstacle[val]].mean())},
            "best_val_mse": float(hist["best_val_mse"]), "seconds": float(hist["seconds"])}


def power_law(n: np.ndarray, err: np.ndarray) -> dict:
    """Least-squares fit of log err = log a - b log n; returns a, b."""
    slope, intercept = np.polyfit(np.log(n), np.log(err), 1)
    return {"a": float(np.exp(intercept)), "b": float(-slope)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fractions", default="1,0.5,0.25")
    ap.add_argument("--epochs", type=int, default=2000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=str(HERE / "data_scaling.json"))
    a = ap.parse_args(argv)
    if not (DATA / "meta.json").exists():
        raise SystemExit(f"data_scaling: {DATA} is missing; run_benchmark.py rebuilds it (see README.md)")
    fractions = [float(f) for f in a.fractions.split(",")]
    if not fractions or any(not 0 < f <= 1 for f in fractions) or 1.0 not in fractions:
        raise SystemExit(f"data_scaling: --fractions {a.fractions!r}; expected shares in (0, 1], 1 among them")
    jobs = [("obstacle", 1.0, a.epochs)] + [(k, f, a.epochs) for k in ("obstacle", "flat") for f in fractions if f < 1]
    with ProcessPoolExecutor(a.workers) as pool:
        runs = list(pool.map(_train, jobs))
    full = runs[0]
    report = {"script": "experiments/jump_warmstart/data_scaling.py", "data": "experiments/jump_warmstart/data_refined",
              "epochs": a.epochs, "runs": runs, "fits": {}}
    distance = json.loads((HERE / "guess_distance.json").read_text()) if (HERE / "guess_distance.json").exists() else None
    for kind in ("flat", "obstacle"):
        pts = [full] + [r for r in runs[1:] if r["kind_reduced"] == kind]
        n = np.array([r["train_rows"][kind] for r in pts], float)
        err = np.array([r["val_mse"][kind] for r in pts])
        fit = power_law(n, err) if len(pts) >= 2 else None
        entry = {"train_rows": n.astype(int).tolist(), "val_mse": err.tolist(), "power_law": fit}
        if fit and fit["b"] > 0 and distance:
            entry["rows_needed_by_alpha"] = [
                {"alpha": row["alpha"], "mean_iterations": row["mean_iterations"],
                 "train_rows": int(round(n[0] * (1 / row["alpha"] ** 2) ** (1 / fit["b"])))}
                for row in distance[kind]["by_alpha"] if 0 < row["alpha"] < 1]
        report["fits"][kind] = entry
    Path(a.out).write_text(json.dumps(report, indent=1))
    print(json.dumps(report["fits"], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
