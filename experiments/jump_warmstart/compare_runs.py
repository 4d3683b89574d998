"""Compare the benchmark's rows (``bench/``) with those of an earlier run, kept in a git commit.

    .venv/bin/python experiments/jump_warmstart/compare_runs.py --old COMMIT [--new COMMIT] [--out FILE]

Per setup: how many commands got another plan (status, IPOPT iterations or a verdict differ) and
the median, over commands, of this run's CPU time over the old run's. On the commands whose plans
are the same in every setup, the heuristic's and the network setup's mean CPU time and the ratio of
their expected times per successful jump in both runs: what a change did to the time alone, apart
from plans that long solves reshuffle by round-off. Writes ``--out`` (JSON) and prints it.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
BENCH = Path("experiments") / "jump_warmstart" / "bench"


def _rows(commit: str | None) -> dict[str, dict[int, dict]]:
    """{setup: {seed: row}} of ``bench/`` in the working tree (None) or at ``commit``."""
    files = sorted((ROOT / BENCH).glob("*_[0-9]*.json"))
    out: dict[str, dict[int, dict]] = {}
    for f in files:
        if commit is None:
            text = f.read_text()
        else:
            res = subprocess.run(["git", "show", f"{commit}:{BENCH / f.name}"], cwd=ROOT, capture_output=True, text=True)
            if res.returncode:
                raise SystemExit(f"compare_runs: {BENCH / f.name} is not in commit {commit}: {res.stderr.strip()}")
            text = res.stdout
        out.setdefault(f.name.rsplit("_", 1)[0], {}).update({r["seed"]: r for r in json.loads(text)})
    return out


def _plan(row: dict) -> tuple:
    return row["status"], row["iterations"], row["opt_success"], row["jump_success"]


def _expected_ms(rows: list[dict]) -> tuple[float, float]:
    ms = np.array([r["cpu_seconds"] for r in rows]) * 1e3
    opt = np.array([r["opt_success"] for r in rows])
    jump = np.array([r["jump_success"] for r in rows])
    return float(ms.mean()), float(ms.mean() / (opt.mean() * jump[opt].mean()))


def compare(old_commit: str, new_commit: str | None = None) -> dict:
    new, old = _rows(new_commit), _rows(old_commit)
    changed: set[int] = set()
    per_setup = {}
    for setup, rows in new.items():
        seeds = sorted(rows)
        diff = [s for s in seeds if _plan(rows[s]) != _plan(old[setup][s])]
        changed.update(diff)
        ratio = [rows[s]["cpu_seconds"] / old[setup][s]["cpu_seconds"] for s in seeds]
        per_setup[setup] = {"commands": len(seeds), "other_plan": len(diff), "median_cpu_time_ratio_new_over_old": float(np.median(ratio))}
    same = sorted(set(new["heuristic"]) - changed)
    subset = {}
    for name, run in (("old", old), ("new", new)):
        (h_ms, h_exp), (n_ms, n_exp) = (_expected_ms([run[st][s] for s in same]) for st in ("heuristic", "network"))
        subset[name] = {"heuristic_mean_ms": h_ms, "network_mean_ms": n_ms, "speedup": h_exp / n_exp}
    return {"old_commit": old_commit, "new_commit": new_commit or "working tree", "per_setup": per_setup, "commands_with_another_plan": len(changed),
            "same_plan_commands": len(same), "same_plan_subset": subset}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--old", required=True, help="git commit holding the earlier run's bench/")
    ap.add_argument("--new", help="git commit of the later run (default: bench/ in the working tree)")
    ap.add_argument("--out", help="JSON written (default: print only)")
    a = ap.parse_args(argv)
    result = compare(a.old, a.new)
    text = json.dumps(result, indent=2)
    if a.out:
        Path(a.out).write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
