"""python -m tools.reference compact src=PATH out=PATH fields=a,b,... [key=value ...]

Writes the compact copy of the full dataset ``src`` (``OUT.npz`` with only ``fields``, stored
losslessly small; ``OUT.json``, the source's metadata unchanged) and records how it was made in
``provenance.json`` beside ``OUT`` (one entry per dataset, keyed by its name): the command, the
git commit it ran at (and whether ``tools/reference`` had uncommitted changes), the fields, and
what made the source.

Keys: src (full dataset, path without suffix), out (path without suffix), fields (comma-separated
field names), source_command (the command that made src, recorded verbatim), source_commit (the
commit src was made at, recorded verbatim), overwrite (1 replaces an existing copy at out).
"""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
from pathlib import Path

from legged_lab.utils.cli_args import key_values, refuse_to_replace

KEYS = {"src", "out", "fields", "source_command", "source_commit", "overwrite"}
REPO_ROOT = Path(__file__).resolve().parents[2]


def git_state(root: Path = REPO_ROOT) -> dict:
    """``{"commit": HEAD or None outside git, "tools_reference_changed": bool or None}``."""

    def git(*args: str) -> str | None:
        try:
            return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return None

    commit = git("rev-parse", "HEAD")
    changes = git("status", "--porcelain", "--", "tools/reference") if commit else None
    return {"commit": commit, "tools_reference_changed": None if changes is None else bool(changes)}


def record(provenance: Path, name: str, entry: dict) -> None:
    """Set ``provenance["datasets"][name] = entry``, keeping the other datasets' entries."""
    data = json.loads(provenance.read_text()) if provenance.is_file() else {}
    data.setdefault("datasets", {})[name] = entry
    data["datasets"] = dict(sorted(data["datasets"].items()))
    provenance.write_text(json.dumps(data, indent=2) + "\n")


def main(argv: list[str]) -> int:
    from . import compact, dataset

    args = key_values(argv, __doc__)
    unknown = set(args) - KEYS
    if unknown:
        raise ValueError(f"compact: unknown keys {sorted(unknown)}\n{__doc__}")
    for key in ("src", "out", "fields"):
        if not args.get(key):
            raise ValueError(f"compact: {key}= is required\n{__doc__}")
    fields = [f for f in args["fields"].split(",") if f]
    out_npz, out_json = dataset.paths(args["out"])
    refuse_to_replace([out_npz, out_json], args)
    arrays, _ = dataset.load(args["src"])
    src_npz, src_json = dataset.paths(args["src"])
    compact.save(args["out"], arrays, fields)
    out_json.write_bytes(src_json.read_bytes())
    # The copy must give back the source's arrays bit for bit.
    back, _ = dataset.load(args["out"], fields)
    for k in fields:
        if back[k].dtype != arrays[k].dtype or back[k].shape != arrays[k].shape or back[k].tobytes() != arrays[k].tobytes():
            raise RuntimeError(f"compact: field {k!r} does not decode to the source's values")
    entry = {
        "command": "python -m tools.reference compact " + " ".join(shlex.quote(a) for a in argv),
        **git_state(),
        "fields": fields,
        "source": {"path": str(args["src"]), "command": args.get("source_command"), "commit": args.get("source_commit")},
        "bytes": {"full_npz": src_npz.stat().st_size, "compact_npz": out_npz.stat().st_size},
    }
    record(out_npz.parent / "provenance.json", out_npz.name.removesuffix(".npz"), entry)
    print(f"wrote {out_npz} ({entry['bytes']['compact_npz']} bytes, from {entry['bytes']['full_npz']}) and {out_json}",
          file=sys.stderr)
    return 0
