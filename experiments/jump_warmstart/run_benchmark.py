"""The warm-start benchmark of issue 6, end to end (resumable at every stage).

    nice -n 10 .venv/bin/python experiments/jump_warmstart/run_benchmark.py [--count 500] [--workers 2]

1. dataset: ``python -m tools.warmstart generate`` over seeds 0..699 into ``data/``, then over
   seeds 2000..2599 with obstacle commands only (where the data is thin; skipped when done); 2. network: ``train`` on the kept jumps -> ``net.pt`` (+ ``net.json``, the training curve);
   the multiplier network: ``duals`` (the kept jumps' constraint multipliers) -> ``duals.pt`` (+ ``duals.json``);
3. the four setups on ``--count`` freshly sampled commands (seeds 1,000,000 + i, never the
   dataset) -> ``bench/`` (per-command rows), ``results.json`` and ``table.md`` here. The CPU model
   comes from /proc/cpuinfo; each worker is one process with one thread.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=500)
    ap.add_argument("--dataset-seeds", type=int, default=700)
    ap.add_argument("--obstacle-seeds", type=int, default=600, help="extra obstacle-only commands, seeds 2000+")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--epochs", type=int, default=2000)
    ap.add_argument("--setups", default="heuristic,network,tracking,direct,network_primal",
                    help="comma list; 'nearest' adds the nearest-dataset-solution baseline, 'network_primal' the "
                         "network start without the predicted multipliers")
    a = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from tools.warmstart.dataset import generate
    from tools.warmstart.evaluate import evaluate
    from tools.warmstart.train import train_from_dir

    data = HERE / "data"
    print(json.dumps(generate(str(data), range(a.dataset_seeds), workers=a.workers)))
    if a.obstacle_seeds:
        print(json.dumps(generate(str(data), range(2000, 2000 + a.obstacle_seeds), workers=a.workers,
                                  obstacle_fraction=1.0)))
    net = HERE / "net.pt"
    if not net.exists():
        print(json.dumps(train_from_dir(str(data), str(net), epochs=a.epochs)))
    duals = HERE / "duals.pt"
    if not duals.exists():
        from tools.warmstart.duals import train_from_dir as train_duals

        print(json.dumps(train_duals(str(data), str(duals))))
    results = evaluate(str(net), str(HERE / "bench"), count=a.count, workers=a.workers, setups=a.setups.split(","),
                       data_dir=str(data), duals_path=str(duals))
    (HERE / "results.json").write_text(json.dumps(results, indent=2))
    (HERE / "table.md").write_text((HERE / "bench" / "table.md").read_text())
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(HERE.parents[1]))
    sys.exit(main())
