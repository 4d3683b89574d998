"""CLI: ``python -m tools.calibrate.synth``.

    python -m tools.calibrate.synth --list
    python -m tools.calibrate.synth --case NAME --out X.mcap [--duration 60] [--seed 0] [--encoding json|ros2] [--holdout]
    python -m tools.calibrate.synth --case NAME --out-dir DIR [--duration 60] [--encoding json|ros2]

``--out`` writes one recording (the case's fit recording, or with ``--holdout`` its holdout
variant; ``--seed`` overrides the seed).  ``--out-dir`` writes ``fit.mcap``, ``holdout.mcap`` and
``truth.json``.  The truth (hidden effects, contract json form) is printed as json on stdout.
Existing files there are kept unless ``--overwrite`` is given.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

from legged_lab.utils.cli_args import check_creatable

from .cases import CASES, get_case
from .generate import OUTPUT_NAMES, generate, generate_case


def _describe(case) -> str:
    eff = "; ".join(
        f"{e['type']} {','.join(e['joints']) or 'all'} {json.dumps(e['params'])}"
        for e in case.to_dict()["effects"]
    )
    return f"{case.name:32s} {case.setup:13s} {eff or '(none)'}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tools.calibrate.synth", description=__doc__.split("\n")[0])
    p.add_argument("--list", action="store_true", help="list the benchmark cases and exit")
    p.add_argument("--case", help="case name (see --list)")
    p.add_argument("--out", help="write one recording to this .mcap")
    p.add_argument("--out-dir", help="write fit.mcap, holdout.mcap and truth.json here")
    p.add_argument("--duration", type=float, default=60.0, help="seconds per recording (default 60)")
    p.add_argument("--seed", type=int, default=None, help="seed (default: the case's)")
    p.add_argument("--encoding", choices=("json", "ros2"), default="json")
    p.add_argument("--holdout", action="store_true", help="with --out: write the holdout variant")
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")
    a = p.parse_args(argv)

    if a.list:
        for case in CASES.values():
            print(_describe(case))
        return 0
    if not a.case or not (a.out or a.out_dir) or (a.out and a.out_dir):
        p.error("give --list, or --case with exactly one of --out / --out-dir")
    if not math.isfinite(a.duration) or a.duration <= 0:
        p.error(f"--duration: {a.duration} s; expected a finite number of seconds > 0")
    try:
        case = get_case(a.case)
    except KeyError as e:
        p.error(str(e.args[0]))
    if a.out_dir and (a.seed is not None or a.holdout):
        p.error("--seed and --holdout go with --out, not --out-dir")
    outputs = [os.path.join(a.out_dir, name) for name in OUTPUT_NAMES] if a.out_dir else [a.out]
    try:  # a real recording given by mistake is never replaced, and a bad path fails before generating
        if a.out_dir:
            check_creatable(a.out_dir, "--out-dir", folder=True)
        for path in outputs:
            check_creatable(path, "--out-dir" if a.out_dir else "--out")
    except ValueError as e:
        p.error(str(e))
    existing = [path for path in outputs if os.path.exists(path)]
    if existing and not a.overwrite:
        p.error(f"{', '.join(existing)} already exist(s); give another path or --overwrite")
    if a.out_dir:
        result = generate_case(case, a.out_dir, a.duration, a.encoding)
        print(json.dumps(result, indent=2))
        return 0
    if a.holdout:
        case = case.holdout()
    md = generate(case, a.out, a.duration, a.seed, a.encoding)
    print(
        f"wrote {md['path']}: {md['n_joint_states']} joint states, {md['n_joint_commands']} commands, "
        f"{md['duration_s']:.1f} s in {md['total_s']:.1f} s",
        file=sys.stderr,
    )
    print(json.dumps({"case": md["case"], "seed": md["seed"], "effects": md["effects"]}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
