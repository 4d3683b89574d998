"""Run the fault-injection suite (tests/faults/) and write its outcome counts to results.json.

    python experiments/faults/run.py [out=experiments/faults/results.json] [workers=2]

Each case injects one fault (a bad config, a corrupted checkpoint or recording, clocks that
disagree, an outlier, a kill during a save or a recording, two runs started together, a seeded
random corruption) and records how legged_lab answered: ``clear_error``, ``recovered``,
``traceback``, ``silent_wrong`` or ``data_lost`` (``tests/faults/conftest.py`` defines them). The
file holds the counts, every case's category and its provenance (commit, device, command, date).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main(argv: list[str]) -> int:
    args = dict(a.split("=", 1) for a in argv)
    out = Path(args.get("out", ROOT / "experiments/faults/results.json"))
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "report.json"
        proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-n", args.get("workers", "2"), "tests/faults"],
                              cwd=ROOT, env=dict(os.environ, FAULTS_REPORT=str(report)))
        faults = json.loads(report.read_text())
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout
    dirty = subprocess.run(["git", "status", "--porcelain", "legged_lab", "tools", "tasks", "tests"], cwd=ROOT,
                           capture_output=True, text=True).stdout.strip()
    result = {
        "what": "outcomes of the fault-injection suite tests/faults/, by category",
        "counts": faults["counts"],
        "cases_total": len(faults["cases"]),
        # the fuzzer's seeded corruptions of a valid recording, one outcome each ("same_values": accepted and
        # decoding to the original's values)
        "fuzzer_corruptions": faults["tallies"],
        "suite_passed": proc.returncode == 0,
        "provenance": {"commit": commit.strip() + ("+uncommitted" if dirty else ""),
                       "device": f"cpu: {platform.processor() or platform.machine()}, {os.cpu_count()} cores",
                       "command": "python experiments/faults/run.py " + " ".join(argv),
                       "date": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%MZ")},
        "cases": faults["cases"],
    }
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result["counts"]), f"({result['cases_total']} cases) -> {out}")
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
