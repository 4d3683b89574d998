"""The warm-start benchmark, end to end (resumable at every stage).

    nice -n 10 .venv/bin/python experiments/jump_warmstart/run_benchmark.py [--count 500] [--workers 2] [--redo]
    .venv/bin/python experiments/jump_warmstart/run_benchmark.py --table-only [--count 500] [--workers 2] [--redo]

1. dataset: ``python -m tools.warmstart generate`` over seeds 0..699 into ``data/``, then over
   seeds 2000..2599 with obstacle commands only (where the data is thin; skipped when done);
2. round-0 networks: ``train`` on the kept jumps -> ``net_round0.pt`` (+ ``.json``, the training curve), the
   multiplier network ``duals`` (the kept jumps' constraint multipliers) -> ``duals_round0.pt``;
   refinement (``tools.warmstart.refine``, ``ROUNDS``): every command of ``data/`` solved again from the
   round-0 networks' start -> ``data_refined1/`` -> round-1 networks; those commands and 1500 new
   obstacle-only seeds (3000..4499) from the round-1 start -> ``data_refined2/`` -> round-2 networks; those
   and 1500 more (4500..5999) from the round-2 start -> ``data_refined3/`` -> round-3 networks; those and
   4000 mixed seeds (6000..9999) from the round-3 start -> ``data_refined/``, on which the benchmark's
   networks ``net.pt`` / ``duals.pt`` are trained, one per command kind (every stage is skipped when
   its output exists);
3. the setups on ``--count`` freshly sampled commands (seeds 1,000,000 + i, never the dataset) ->
   ``bench/`` (per-command rows and ``bench/table.md``), and the ``warm_start_table`` entry of
   ``results.json`` here, with its provenance (commit, device, command, date). The CPU model comes
   from /proc/cpuinfo; each worker is one process with one thread.

``--table-only`` runs step 3 alone, on the ``net.pt`` and ``duals.pt`` here (``duals.pt`` is not in
git's tree: ``git show 7f9c0e5:experiments/jump_warmstart/duals.pt > experiments/jump_warmstart/duals.pt``).
Argparse rather than key=value: the options are this script's switches, no config is overridden.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# Repository-relative (main() runs from the root): the networks and their training reports record
# the paths they were given, and a committed file names no machine's folders.
HERE = Path("experiments") / "jump_warmstart"
# The refinement rounds (tools.warmstart.refine): output directory, first new seed, new seeds, IPOPT
# options on top of DUAL_WARM_START_OPTIONS, obstacle share of the new seeds before the validity
# check. Rounds 1 and 2 push the slacks 1e-6 (1e-9 with the multipliers) from their bounds, not 1e-3:
# net.pt is trained on data made that way. Round 4 adds mixed commands (about 1 in 6 valid ones has
# an obstacle, as in the benchmark), so that the last round's data is not mostly obstacle jumps.
_SMALL_SLACK_PUSH = {"ipopt.slack_bound_push": 1e-6, "ipopt.slack_bound_frac": 1e-6,
                     "ipopt.warm_start_slack_bound_push": 1e-9, "ipopt.warm_start_slack_bound_frac": 1e-9}
ROUNDS = (("data_refined1", 0, 0, _SMALL_SLACK_PUSH, 1.0), ("data_refined2", 3000, 1500, _SMALL_SLACK_PUSH, 1.0),
          ("data_refined3", 4500, 1500, None, 1.0), ("data_refined", 6000, 4000, None, 0.5))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=500)
    ap.add_argument("--dataset-seeds", type=int, default=700)
    ap.add_argument("--obstacle-seeds", type=int, default=600, help="extra obstacle-only commands, seeds 2000+")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--epochs", type=int, default=2000)
    ap.add_argument("--table-only", action="store_true",
                    help="only the setups on the commands (step 3), with net.pt and duals.pt as they are")
    ap.add_argument("--redo", action="store_true",
                    help="delete bench/'s per-command rows first, so that no row of an earlier run is reused")
    ap.add_argument("--setups", default="heuristic,network,tracking,direct,network_primal",
                    help="comma list; 'nearest' adds the nearest-dataset-solution baseline, 'network_primal' the "
                         "network start without the predicted multipliers")
    a = ap.parse_args(argv)
    os.chdir(ROOT)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    data = HERE / "data"
    net, duals = HERE / "net.pt", HERE / "duals.pt"
    if not a.table_only:
        build_networks(a, data, net, duals)
    missing = [str(p) for p in (net, duals) if not p.exists()]
    if missing:
        ap.error(f"{', '.join(missing)} missing (duals.pt: git show 7f9c0e5:{duals} > {duals})")
    from tools.warmstart.evaluate import cpu_model, evaluate

    if a.redo:
        for f in (HERE / "bench").glob("*.json"):
            f.unlink()
    results = evaluate(str(net), str(HERE / "bench"), count=a.count, workers=a.workers, setups=a.setups.split(","),
                       data_dir=str(data), duals_path=str(duals))
    path = HERE / "results.json"
    report = json.loads(path.read_text()) if path.exists() else {}
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    report["warm_start_table"] = {
        "provenance": {"commit": commit or "unknown", "date": datetime.now(timezone.utc).strftime("%Y-%m-%d"),
                       "device": f"CPU {cpu_model()}, {a.workers} single-threaded worker processes",
                       "command": shlex.join(["python", "experiments/jump_warmstart/run_benchmark.py", *sys.argv[1:]]),
                       "commands": f"seeds 1000000..{1_000_000 + a.count - 1} of tools.warmstart.sampling.command_for_seed"},
        "setups": results}
    path.write_text(json.dumps(report, indent=2) + "\n")
    return 0


def build_networks(a, data: Path, net: Path, duals: Path) -> None:
    """Steps 1 and 2: the dataset, the refinement rounds and the benchmark's networks (each skipped when done)."""
    from tools.warmstart.dataset import generate
    from tools.warmstart.train import train_from_dir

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
    # one network per command kind (tools.warmstart.network.KindSplitNet); rounds 1-4 start from one
    # network for both kinds
    nets(source, net, duals, by_kind=True)


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
