"""Fold two checkouts' behaviour into ``experiments/redesign_check.json``.

    python experiments/redesign_check/compare.py before=DIR after=DIR check_before=FILE check_after=FILE \
        [bench_before=F,F,...] [bench_after=F,F,...] [jump=FILE] [tree_after=DIR] [out=experiments/redesign_check.json]

``DIR`` are the two checkouts (their tracked trees are measured as the GPU device counts them, and
their calibrator benchmark rows are read from ``experiments/calibration/cases/``); ``FILE`` are
``check.py``'s outputs there. ``bench_*`` are further ``check.py`` outputs with ``bench`` (runs of the
two checkouts taken in turn, so load on the machine falls on both alike); their medians are compared.
``jump`` is ``python -m tools.warmstart compare old=BEFORE new=AFTER``'s output on the two checkouts'
warm-start rows; ``tree_after`` the checkout whose tree is measured as the result (default ``after``).
"""

from __future__ import annotations

import json
import platform
import statistics
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

CALIBRATION_FIELDS = ("identified", "verdict", "holdout_gap_before", "holdout_gap_after")


def _git(root: str, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, check=True).stdout


def tree_figures(root: str) -> dict:
    """Size of the tracked tree as ``tar cf - $(git ls-files) | wc -c`` gives it, its file count and largest file."""
    files = _git(root, "ls-files").split()
    tar = subprocess.run(["tar", "cf", "-", *files], cwd=root, capture_output=True, check=True).stdout
    largest = max(files, key=lambda f: (Path(root) / f).stat().st_size)
    return {"commit": _git(root, "rev-parse", "--short", "HEAD").strip(), "tar_bytes": len(tar),
            "tracked_files": len(files), "largest_file": largest,
            "largest_file_bytes": (Path(root) / largest).stat().st_size}


def calibration_rows(root: str, cases: list[str] | None = None) -> dict:
    """The benchmark rows under ``experiments/calibration/cases`` (only ``cases``, when given)."""
    rows = {}
    for path in sorted((Path(root) / "experiments/calibration/cases").glob("*.json")):
        if cases is not None and path.stem not in cases:
            continue
        row = json.loads(path.read_text())
        rows[path.stem] = {k: row.get(k) for k in CALIBRATION_FIELDS}
    return rows


def bench_medians(paths: list[str]) -> dict:
    runs = [json.loads(Path(p).read_text())["bench"] for p in paths]
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]} | {"runs": len(runs)}


def same(before, after) -> bool:
    return json.dumps(before, sort_keys=True) == json.dumps(after, sort_keys=True)


def main(argv: list[str]) -> None:
    args = dict(a.split("=", 1) for a in argv)
    check = {s: json.loads(Path(args[f"check_{s}"]).read_text()) for s in ("before", "after")}
    steps = {t: {"before": check["before"]["steps"].get(t), "after": check["after"]["steps"].get(t),
                 "bit_identical": same(check["before"]["steps"].get(t), check["after"]["steps"].get(t))}
             for t in sorted(set(check["before"]["steps"]) | set(check["after"]["steps"]))}
    calib = {"after": calibration_rows(args["after"])}
    calib["before"] = calibration_rows(args["before"], list(calib["after"]))
    result = {
        "what": "behaviour of the layout redesign's result against the layout before it, on CPU",
        "provenance": {
            "commits": {s: check[s]["commit"] for s in ("before", "after")},
            "device": f"cpu: {platform.processor() or platform.machine()}, shared 2-core machine",
            "command": "python " + " ".join(["experiments/redesign_check/compare.py", *argv]),
            "date": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%MZ"),
        },
        "tree": {"before": tree_figures(args["before"]), "after": tree_figures(args.get("tree_after", args["after"]))},
        "task_steps": {"what": "digest of 20 seeded steps of 4 worlds per task (check.py step_digest)",
                       "all_bit_identical": all(v["bit_identical"] for v in steps.values()), "tasks": steps},
        "training": {"what": "seeded 3-iteration velocity-go1 training: final weights digest, per-iteration "
                             "tracking error, closing evaluation",
                     "before": check["before"]["training"], "after": check["after"]["training"],
                     "bit_identical": same(check["before"]["training"], check["after"]["training"])},
        "calibration": {"what": "experiments/calibration/run_benchmark.py --threads 1 --duration 8 --cases null "
                                "coulomb_friction concealed_latency_one_joint backlash, in each checkout",
                        "before": calib["before"], "after": calib["after"],
                        "same_verdicts": all(same(calib["before"][c]["verdict"], calib["after"].get(c, {}).get("verdict"))
                                             for c in calib["before"]),
                        "bit_identical": same(calib["before"], calib["after"])},
    }
    if "jump" in args:
        jump = json.loads(Path(args["jump"]).read_text())
        result["jump_warm_start"] = {
            "what": "python -m tools.warmstart evaluate count=20 workers=1 setups=heuristic,network,tracking,direct,"
                    "network_primal in each checkout (the committed net.pt, duals.pt of 7f9c0e5), then compare: "
                    "IPOPT status, iterations and verdict per command",
            "same_plan_commands": jump["same_plan_commands"], "commands_with_another_plan": jump["commands_with_another_plan"],
            "median_cpu_time_ratio_after_over_before": {k: v["median_cpu_time_ratio_new_over_old"]
                                                        for k, v in jump["per_setup"].items()}}
    if "bench_before" in args:
        bench = {s: bench_medians(args[f"bench_{s}"].split(",")) for s in ("before", "after")}
        bench["after_over_before"] = {k: bench["after"][k] / bench["before"][k] for k in bench["before"] if k != "runs"}
        result["bench"] = {"what": "legged_lab.bench velocity-go1, 64 worlds, CPU; runs alternated between the "
                                   "checkouts, medians", **bench}
    result["elsewhere"] = json.loads((Path(__file__).parent / "elsewhere.json").read_text())
    out = Path(args.get("out", "experiments/redesign_check.json"))
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
