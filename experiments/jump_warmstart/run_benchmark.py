"""The warm-start benchmark of issue 6, end to end (resumable at every stage).

    nice -n 10 .venv/bin/python experiments/jump_warmstart/run_benchmark.py [--count 500] [--workers 2]

1. dataset: ``python -m tools.warmstart generate`` over seeds 0..699 into ``data/``, then over
   seeds 2000..2599 with obstacle commands only (where the data is thin; skipped when done);
2. round-0 networks: ``train`` on the kept jumps -> ``net_round0.pt`` (+ ``.json``, the training curve), the
   multiplier network ``duals`` (the kept jumps' constraint multipliers) -> ``duals_round0.pt``;
   refinement (``tools/warmstart/refine.py``, ``ROUNDS``): every command of ``data/`` solved again from the
   round-0 networks' start -> ``data_refined1/`` -> round-1 networks; those commands and 1500 new
   obstacle-only seeds (3000..4499) from the round-1 start -> ``data_refined2/`` -> round-2 networks; those
   and 1500 more (4500..5999) from the round-2 start -> ``data_refined3/`` -> round-3 networks; those and
   4000 mixed seeds (6000..9999) from the round-3 start -> ``data_refined/``, on which the benchmark's
   networks ``net.pt`` / ``duals.pt`` are trained, one per command kind (every stage is skipped when
   its output exists);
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

ROOT = Path(__file__).resolve().parents[2]
# Repository-relative (main() runs from the root): the networks and their training reports record
# the paths they were given, and a committed file names no machine's folders.
HERE = Path("experiments") / "jump_warmstart"
# The refinement rounds (tools/warmstart/refine.py): output directory, new obstacle-only seeds (first,
# count) and the IPOPT options that differ from today's DUAL_WARM_START_OPTIONS. Rounds 1 and 2 ran
# before the slacks' warm-start push went from 1e-9 to 1e-3 (tools/warmstart/evaluate.py), with
# these. In the tree: net.pt / duals.pt (trained on the last round's data_refined/, which is in commit
# 3142eb4; the round-0 networks are session 5's net.pt / duals.pt, commit aded966); every round's
# dataset and network is rebuilt when net.pt is missing.
_SESSION5_PUSH = {"ipopt.slack_bound_push": 1e-6, "ipopt.slack_bound_frac": 1e-6,
                  "ipopt.warm_start_slack_bound_push": 1e-9, "ipopt.warm_start_slack_bound_frac": 1e-9}
# Each round: (output directory, first new seed, new seeds, IPOPT options, obstacle share of the new
# seeds before the validity check). Round 4 adds mixed commands (about 1 in 6 valid ones has an
# obstacle, as in the benchmark): the round-3 network fit its training rows 10x better than its
# validation rows (MSE 0.0008 vs 0.0091), and only 503 of its 1306 rows were flat jumps.
ROUNDS = (("data_refined1", 0, 0, _SESSION5_PUSH, 1.0), ("data_refined2", 3000, 1500, _SESSION5_PUSH, 1.0),
          ("data_refined3", 4500, 1500, None, 1.0), ("data_refined", 6000, 4000, None, 0.5))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=500)
    ap.add_argument("--dataset-seeds", type=int, default=700)
    ap.add_argument("--obstacle-seeds", type=int, default=600, help="extra obstacle-only commands, seeds 2000+")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--epochs", type=int, default=2000)
    ap.add_argument("--redo", action="store_true",
                    help="delete bench/'s per-command rows first, so that no row of an earlier run is reused")
    ap.add_argument("--setups", default="heuristic,network,tracking,direct,network_primal",
                    help="comma list; 'nearest' adds the nearest-dataset-solution baseline, 'network_primal' the "
                         "network start without the predicted multipliers")
    a = ap.parse_args(argv)
    os.chdir(ROOT)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from tools.warmstart.dataset import generate
    from tools.warmstart.evaluate import evaluate
    from tools.warmstart.train import train_from_dir

    data = HERE / "data"
    print(json.dumps(generate(str(data), range(a.dataset_seeds), workers=a.workers)))
    if a.obstacle_seeds:
        print(json.dumps(generate(str(data), range(2000, 2000 + a.obstacle_seeds), workers=a.workers,
                                  obstacle_fraction=1.0)))
    from tools.warmstart.duals import train_from_dir as train_duals
    from tools.warmstart.refine import refine

    def nets(data_dir, net, duals, by_kind=False):
        if not net.exists():
            print(json.dumps(train_from_dir(str(data_dir), str(net), epochs=a.epochs, by_kind=by_kind)))
        if not duals.exists():
            print(json.dumps(train_duals(str(data_dir), str(duals), by_kind=by_kind)))

    net, duals = HERE / "net.pt", HERE / "duals.pt"
    source = data
    for r, (out, first, count, options, obstacle_fraction) in enumerate(ROUNDS, start=1):
        trained = HERE / (f"net_round{r}.pt" if r < len(ROUNDS) else "net.pt")
        if net.exists() or trained.exists():
            # the round was finished (a round's network is trained only then); its data may be gone
            source = HERE / out
            continue
        nets(source, HERE / f"net_round{r - 1}.pt", HERE / f"duals_round{r - 1}.pt")
        new = range(first, first + count) if count else None
        print(json.dumps(refine(str(source), str(HERE / f"net_round{r - 1}.pt"), str(HERE / out),
                                str(HERE / f"duals_round{r - 1}.pt"), workers=a.workers, new_seeds=new,
                                obstacle_fraction=obstacle_fraction, ipopt_options=options)))
        source = HERE / out
    # one network per command kind (tools.warmstart.network.KindSplitNet; README.md, session 12); rounds
    # 1-4 started from one network for both kinds
    nets(source, net, duals, by_kind=True)
    if a.redo:
        for f in (HERE / "bench").glob("*.json"):
            f.unlink()
    results = evaluate(str(net), str(HERE / "bench"), count=a.count, workers=a.workers, setups=a.setups.split(","),
                       data_dir=str(data), duals_path=str(duals))
    (HERE / "results.json").write_text(json.dumps(results, indent=2))
    (HERE / "table.md").write_text((HERE / "bench" / "table.md").read_text())
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
