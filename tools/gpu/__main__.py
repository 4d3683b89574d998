"""python -m tools.gpu limit [repo=.] [margin_bytes=1048576]
python -m tools.gpu rebundle [root=.gpu] [max_bytes=N] [repo=.] [margin_bytes=1048576]
python -m tools.gpu kernels out=FILE.tgz tasks=TASK[,TASK...] [arch=90]

limit     the working tree's bytes as a call carries it, and what that leaves one wheel bundle
rebundle  repack root/b1, b2, ... to at most max_bytes each (default: the limit the tree leaves now)
kernels   compile the tasks' MuJoCo Warp kernels for sm_ARCH into a kernel-cache archive
"""

from __future__ import annotations

import sys

from legged_lab.utils.cli_args import key_values, number

from .bundles import MARGIN_BYTES, bundle_limit, rebundle, tree_bytes

KEYS = {"limit": {"repo", "margin_bytes"}, "rebundle": {"root", "max_bytes", "repo", "margin_bytes"},
        "kernels": {"out", "tasks", "arch"}}


def _limit(args: dict) -> tuple[int, int]:
    tree = tree_bytes(args.get("repo", "."))
    return tree, bundle_limit(tree, int(number(args, "margin_bytes", MARGIN_BYTES, integer=True, lowest=0, above=False)))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] not in KEYS:
        print(__doc__)
        return 0 if argv and argv[0] in ("-h", "--help", "help") else 2
    command = argv[0]
    try:
        args = key_values(argv[1:], __doc__)
        if unknown := sorted(set(args) - KEYS[command]):
            raise ValueError(f"{command}: unknown keys {unknown}")
        if command == "limit":
            tree, room = _limit(args)
            print(f"tree {tree} bytes; a bundle may hold {room} bytes")
        elif command == "rebundle":
            if "max_bytes" in args:
                room = int(number(args, "max_bytes", 0, integer=True, lowest=0))
            else:
                tree, room = _limit(args)
                print(f"tree {tree} bytes; bundles of at most {room} bytes")
            loads = rebundle(args.get("root", ".gpu"), room)
            for i, used in enumerate(loads):
                print(f"b{i + 1}: {used} bytes")
            print(f"{len(loads)} bundles")
        else:
            from .kernels import compile_kernels

            if "out" not in args or not args.get("tasks"):
                raise ValueError("kernels: out=FILE.tgz and tasks=TASK[,TASK...] are required")
            compile_kernels(args["out"], [t for t in args["tasks"].split(",") if t],
                            int(number(args, "arch", 90, integer=True, lowest=0)))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
