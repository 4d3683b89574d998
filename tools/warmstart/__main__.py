"""CLI of the warm-start tools.

    python -m tools.warmstart generate out=DIR [robot=mini_cheetah] [first=0] [count=600] [workers=2] [chunk=20] [obstacle_fraction=0.5]
    python -m tools.warmstart train data=DIR out=NET.pt [epochs=2000] [lr=1e-3] [seed=0] [by_kind=0]
    python -m tools.warmstart duals data=DIR out=DUALS.pt [epochs=600] [seed=0] [by_kind=0]
    python -m tools.warmstart evaluate net=NET.pt out=DIR [count=500] [first=1000000] [workers=2] [duals=DUALS.pt]
           [setups=heuristic,network,tracking,direct[,nearest,network_primal]] [data=DIR (for nearest)]
    python -m tools.warmstart verify data=DIR [robot=mini_cheetah] [workers=2]
    python -m tools.warmstart refine data=DIR net=NET.pt out=DIR2 [duals=DUALS.pt] [workers=2] [first=F count=C obstacle_fraction=S min_height=H resolve=1]
    python -m tools.warmstart export data=DIR out=LIBRARY.npz [robot=mini_cheetah] [max_jumps=200] [obstacle_share=S]
    python -m tools.warmstart compare old=DIR new=DIR [out=FILE.json]

``generate`` appends shards to DIR and skips seeds already there (resumable). ``train``, ``duals`` and
``export`` stop rather than replace an existing out= file, unless overwrite=1. ``evaluate`` samples
fresh commands (seeds ``first`` .. ``first + count - 1``, disjoint from the dataset's), runs the four
setups and writes ``results.json`` and ``table.md`` to DIR (per-command rows in chunk files; resumable).
``duals`` re-solves the kept jumps from their solutions for their constraint multipliers and
trains the multiplier network (the ``network`` setup starts from its multipliers when ``duals=`` is
given). ``verify`` re-runs the simulated check on a dataset's converged plans (after a change of the
tracking controller) and rewrites the verdicts. ``refine`` solves every command of DIR again from the
network's start (and the new seeds F .. F + C - 1, when given) into DIR2 (``refine.py``). ``export`` writes the jump library of the RL task (``tasks/jumping``) from a dataset's kept jumps.
``compare`` checks a rerun of ``evaluate`` (new=) against an earlier one (old=) row by row (``compare.py``):
the commands whose plan (status, iterations, verdicts) differs, and the CPU time ratios; it prints the
JSON and writes it to out= when given.
"""

from __future__ import annotations

import json
import os
import sys

from legged_lab.utils.cli_args import check_creatable, flag, key_values, number, refuse_to_replace


def _int(args: dict, key: str, default: int, lowest: int | None = 0, above: bool = True) -> int:
    return number(args, key, default, integer=True, lowest=lowest, above=above)


def _file(args: dict, key: str, kind: str) -> None:
    """An input path that must exist, checked before any work starts (an evaluation runs for minutes)."""
    if key in args and not os.path.exists(args[key]):
        raise ValueError(f"{key}: {args[key]} does not exist (expected {kind})")


def _check(args: dict, known: set[str], required: set[str], cmd: str) -> None:
    unknown = set(args) - known
    if unknown:
        raise ValueError(f"{cmd}: unknown keys {sorted(unknown)}; known: {sorted(known)}")
    missing = required - set(args)
    if missing:
        raise ValueError(f"{cmd}: missing {sorted(missing)}\n{__doc__}")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] not in ("generate", "train", "duals", "evaluate", "export", "verify", "refine",
                                       "compare"):
        print(__doc__)
        return 2
    try:
        return _run(argv[0], key_values(argv[1:], __doc__))
    except (ValueError, FileNotFoundError) as e:  # a bad key, number or path: the message names it
        print(f"error: {e}", file=sys.stderr)
        return 2


def _compare(args: dict[str, str]) -> None:
    from .compare import compare, load_rows

    text = json.dumps(compare(load_rows(args["old"]), load_rows(args["new"])), indent=2)
    if "out" in args:
        with open(args["out"], "w") as f:
            f.write(text + "\n")
    print(text)


def _run(cmd: str, args: dict[str, str]) -> int:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    for key, kind in (("data", "a dataset folder of python -m tools.warmstart generate"),
                      ("net", "a network of python -m tools.warmstart train"),
                      ("duals", "a multiplier network of python -m tools.warmstart duals")):
        _file(args, key, kind)
    if cmd in ("generate", "refine", "evaluate") and "out" in args:  # folders they resume into, made later
        check_creatable(args["out"], "out", folder=True)
    for key in ("net", "duals"):
        if key in args and cmd in ("evaluate", "refine"):  # read here: the worker processes would die on it
            from .network import load_net

            try:
                load_net(args[key])
            except ValueError as e:
                raise ValueError(f"{key}: {e}") from None
    if cmd == "generate":
        _check(args, {"out", "robot", "first", "count", "workers", "chunk", "obstacle_fraction"}, {"out"}, cmd)
        from .dataset import generate

        first, count = _int(args, "first", 0, above=False), _int(args, "count", 600)
        counts = generate(args["out"], range(first, first + count), robot=args.get("robot", "mini_cheetah"),
                          workers=_int(args, "workers", 2), chunk=_int(args, "chunk", 20),
                          obstacle_fraction=number(args, "obstacle_fraction", 0.5, lowest=0, above=False, highest=1))
        print(json.dumps(counts))
    elif cmd == "train":
        _check(args, {"data", "out", "epochs", "lr", "seed", "by_kind", "overwrite"}, {"data", "out"}, cmd)
        refuse_to_replace([args["out"]], args)
        from .train import train_from_dir

        print(json.dumps(train_from_dir(args["data"], args["out"], epochs=_int(args, "epochs", 2000),
                                        lr=number(args, "lr", 1e-3, lowest=0), seed=_int(args, "seed", 0, lowest=None),
                                        by_kind=flag(args, "by_kind"))))
    elif cmd == "duals":
        _check(args, {"data", "out", "epochs", "seed", "by_kind", "overwrite"}, {"data", "out"}, cmd)
        refuse_to_replace([args["out"]], args)
        from .duals import train_from_dir as train_duals

        print(json.dumps(train_duals(args["data"], args["out"], epochs=_int(args, "epochs", 600),
                                     seed=_int(args, "seed", 0, lowest=None), by_kind=flag(args, "by_kind"))))
    elif cmd == "verify":
        _check(args, {"data", "robot", "workers"}, {"data"}, cmd)
        from .dataset import reverify

        print(json.dumps(reverify(args["data"], robot=args.get("robot", "mini_cheetah"), workers=_int(args, "workers", 2))))
    elif cmd == "refine":
        _check(args, {"data", "net", "out", "duals", "workers", "first", "count", "obstacle_fraction", "min_height",
                      "resolve"},
               {"data", "net", "out"}, cmd)
        from .refine import refine

        new = range(_int(args, "first", 0, above=False), _int(args, "first", 0, above=False) + _int(args, "count", 0)) if "count" in args else None
        print(json.dumps(refine(args["data"], args["net"], args["out"], duals_path=args.get("duals"),
                                workers=_int(args, "workers", 2), new_seeds=new,
                                obstacle_fraction=number(args, "obstacle_fraction", 0.5, lowest=0, above=False, highest=1),
                                min_height=number(args, "min_height", 0.0, "m"),
                                resolve=flag(args, "resolve", "1"))))
    elif cmd == "compare":
        _check(args, {"old", "new", "out"}, {"old", "new"}, cmd)
        _compare(args)
    elif cmd == "export":
        _check(args, {"data", "out", "robot", "max_jumps", "obstacle_share", "overwrite"}, {"data", "out"}, cmd)
        refuse_to_replace([args["out"]], args)
        from .export import export

        print(json.dumps(export(args["data"], args["out"], robot=args.get("robot", "mini_cheetah"),
                                max_jumps=_int(args, "max_jumps", 200),
                                obstacle_share=number(args, "obstacle_share", 0, lowest=0, above=False, highest=1) if "obstacle_share" in args else None)))
    else:
        _check(args, {"net", "out", "count", "first", "workers", "setups", "data", "duals"}, {"net", "out"}, cmd)
        from .evaluate import SETUPS, evaluate

        setups = args.get("setups", ",".join(SETUPS)).split(",")
        evaluate(args["net"], args["out"], count=_int(args, "count", 500), first=_int(args, "first", 1_000_000, above=False),
                 workers=_int(args, "workers", 2), setups=setups, data_dir=args.get("data"),
                 duals_path=args.get("duals"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
