"""Fold one run of ``run.sh`` into results.json: multi-GPU throughput against one GPU.

    python experiments/multigpu/collect.py DIR [--out experiments/multigpu/results.json] [--commit HASH]

DIR holds ``one_gpu.json`` and ``ranks_N.json`` (the two trainings' summary.json); the figures are
``tools.bench.fold_scaling``'s. The provenance names the commit (this checkout's HEAD unless
``--commit``), the date of the N-rank summary (UTC), the GPUs (DIR/gpus.txt) and the command.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # the checkout's packages, not an installed copy

from tools.bench import file_date, fold_scaling, git_commit  # noqa: E402

COMMAND = "OUT=DIR bash experiments/multigpu/run.sh; python experiments/multigpu/collect.py DIR"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--out", type=Path, default=HERE / "results.json")
    ap.add_argument("--commit", default=None)
    a = ap.parse_args(argv)
    try:
        result = fold_scaling(a.run_dir)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    gpus = a.run_dir / "gpus.txt"
    result["provenance"] = {
        "commit": a.commit or git_commit(HERE), "date": file_date(next(a.run_dir.glob("ranks_*.json"))),
        "device": gpus.read_text().strip().replace("\n", "; ") if gpus.exists() else result["gpu"],
        "command": COMMAND}
    a.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
