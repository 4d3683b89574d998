"""Two runs of ``evaluate`` on the same commands, row by row: which plans differ, and by how much time.

A plan is a row's (IPOPT status, iterations, optimization verdict, jump verdict); these are
deterministic for a given code and network, so a rerun after a pure refactor must give the same
plan on every row, while the CPU times move with the machine and its load. Per setup: how many
commands got another plan and the median, over commands, of the new CPU time over the old one. On
the commands whose plans are the same in every setup, the heuristic's and the network setup's mean
CPU time and the ratio of their expected times per successful jump in both runs: what a change did
to the time alone, apart from plans that long solves reshuffle by round-off.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def load_rows(bench_dir: str) -> dict[str, dict[int, dict]]:
    """{setup: {seed: row}} from the per-chunk row files ``<setup>_<first seed>.json`` of ``bench_dir``."""
    out: dict[str, dict[int, dict]] = {}
    for f in sorted(Path(bench_dir).glob("*_[0-9]*.json")):
        out.setdefault(f.name.rsplit("_", 1)[0], {}).update({r["seed"]: r for r in json.loads(f.read_text())})
    if not out:
        raise FileNotFoundError(f"{bench_dir}: no row files <setup>_<seed>.json of python -m tools.warmstart evaluate")
    return out


def plan_of(row: dict) -> tuple:
    """What a rerun must reproduce exactly: (status, iterations, optimization verdict, jump verdict)."""
    return row["status"], row["iterations"], row["opt_success"], row["jump_success"]


def _expected_ms(rows: list[dict]) -> tuple[float, float]:
    """(mean CPU ms a solve, expected CPU ms per successful jump) of ``rows``."""
    ms = np.array([r["cpu_seconds"] for r in rows]) * 1e3
    opt = np.array([r["opt_success"] for r in rows])
    jump = np.array([r["jump_success"] for r in rows])
    return float(ms.mean()), float(ms.mean() / (opt.mean() * jump[opt].mean()))


def compare(old: dict[str, dict[int, dict]], new: dict[str, dict[int, dict]]) -> dict:
    """``new``'s rows (``load_rows``) against ``old``'s, on ``new``'s commands (which ``old`` must hold)."""
    changed: set[int] = set()
    per_setup = {}
    for setup, rows in new.items():
        seeds = sorted(rows)
        missing = [s for s in seeds if s not in old.get(setup, {})]
        if missing:
            raise ValueError(f"compare: the old run has no {setup} row for seeds {missing[:5]} ({len(missing)} in all)")
        diff = [s for s in seeds if plan_of(rows[s]) != plan_of(old[setup][s])]
        changed.update(diff)
        ratio = [rows[s]["cpu_seconds"] / old[setup][s]["cpu_seconds"] for s in seeds]
        per_setup[setup] = {"commands": len(seeds), "other_plan": len(diff), "other_plan_seeds": diff,
                            "median_cpu_time_ratio_new_over_old": float(np.median(ratio))}
    out = {"per_setup": per_setup, "commands_with_another_plan": len(changed)}
    same = sorted(set(new.get("heuristic", {})) - changed)
    if "network" in new and same:
        out["same_plan_commands"] = len(same)
        subset = {}
        for name, run in (("old", old), ("new", new)):
            (h_ms, h_exp), (n_ms, n_exp) = (_expected_ms([run[st][s] for s in same]) for st in ("heuristic", "network"))
            subset[name] = {"heuristic_mean_ms": h_ms, "network_mean_ms": n_ms, "speedup": h_exp / n_exp}
        out["same_plan_subset"] = subset
    return out
