"""Fold a velocity-go1 training run's summary.json into experiments/velocity/results.json.

    python experiments/velocity/collect.py SUMMARY.json "COMMAND" [--commit HASH]

The figures are ``tools.bench.training_result``'s; the provenance names the commit (this checkout's
HEAD unless ``--commit``), the date the summary was written (UTC), the GPU and ``COMMAND``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # the checkout's packages, not an installed copy

from tools.bench import file_date, git_commit, training_result  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("summary", type=Path)
    ap.add_argument("command", nargs="?", default="")
    ap.add_argument("--commit", default=None)
    a = ap.parse_args(argv)
    result = training_result(json.loads(a.summary.read_text()))
    result["provenance"] = {"commit": a.commit or git_commit(HERE), "date": file_date(a.summary),
                            "device": result["gpu"], "command": a.command}
    (HERE / "results.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
