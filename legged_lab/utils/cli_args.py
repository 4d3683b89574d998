"""``key=value`` command lines of the tools: parsing, and numbers checked with messages that name the key.

The tools (``tools.reference``, ``tools.trajopt``, ``tools.warmstart``, ``tools.latent toy``) take flat
string arguments rather than a dataclass config; these keep their bad-input messages the same
everywhere: the key, what was expected (with the unit), and what was given.
"""

from __future__ import annotations

import math
import os
import tempfile


def key_values(argv: list[str], usage: str = "") -> dict[str, str]:
    """``["a=1", "b=x"]`` -> ``{"a": "1", "b": "x"}``; an argument without ``=`` is a ``ValueError``."""
    out = {}
    for arg in argv:
        if "=" not in arg:
            raise ValueError(f"expected key=value, got {arg!r}" + (f"\n{usage}" if usage else ""))
        key, value = arg.split("=", 1)
        out[key.strip()] = value.strip()
    return out


def number(args: dict[str, str], key: str, default: float, unit: str = "", integer: bool = False,
           lowest: float | None = None, above: bool = True, highest: float | None = None) -> float:
    """``args[key]`` (or ``default``) as a finite float, or an int with ``integer``, that is above
    ``lowest`` (at least it, with ``above=False``) and at most ``highest``; otherwise a
    ``ValueError`` naming the key."""
    raw = str(args.get(key, default))
    kind = "an integer" if integer else "a number"
    bound = "" if lowest is None else f" {'>' if above else '>='} {lowest:g}"
    bound += "" if highest is None else f"{' and' if bound else ''} <= {highest:g}"
    try:
        value = int(raw) if integer else float(raw)
    except ValueError:
        value = None
    if value is None or not math.isfinite(value) or (highest is not None and value > highest) or (
            lowest is not None and (value <= lowest if above else value < lowest)):
        raise ValueError(f"{key}: expected {kind}{bound}{f' ({unit})' if unit else ''}, got {raw!r}")
    return value


def flag(args: dict, key: str, default: str = "0") -> bool:
    """A 0/1 switch (also true/false, yes/no); anything else is an error that names the key."""
    value = str(args.get(key, default)).lower()
    if value not in ("0", "1", "true", "false", "yes", "no"):
        raise ValueError(f"{key}: expected 0 or 1, got {args[key]!r}")
    return value in ("1", "true", "yes")


def check_creatable(path: str | os.PathLike, key: str, folder: bool = False,
                    error: type[ValueError] = ValueError) -> None:
    """An ``error`` naming ``key`` unless ``path`` can be written: a ``folder`` (or, without it, a
    file) that exists as one or can be made under the nearest existing folder above it, which must be
    writable. Meant for before the minutes of work whose result goes there. Permissions do not tell
    it all (root passes every check, /proc and read-only mounts refuse anyway), so a probe file is
    made in the folder that would hold the result and removed again; nothing else is created."""
    path = os.path.abspath(path)
    want, other = ("a folder", "is a file") if folder else ("a file", "is a folder")
    if os.path.exists(path):
        if os.path.isdir(path) != folder:
            raise error(f"{key}: {path!r} {other}; expected {want}")
        if not os.access(path, os.W_OK | (os.X_OK if folder else 0)):
            raise error(f"{key}: no permission to write {path!r}")
        _probe_write(path if folder else os.path.dirname(path), path, key, error)
        return
    base = os.path.dirname(path)
    while not os.path.exists(base):
        base = os.path.dirname(base)
    if not os.path.isdir(base):
        raise error(f"{key}: {base!r} is a file, so {path!r} cannot be created")
    if not os.access(base, os.W_OK | os.X_OK):
        raise error(f"{key}: no permission to write in {base!r}")
    _probe_write(base, path, key, error)


def _probe_write(folder: str, path: str, key: str, error: type[ValueError]) -> None:
    """Make and remove an empty file in ``folder``; ``error`` naming ``key`` and ``path`` if that fails."""
    try:
        handle, probe = tempfile.mkstemp(prefix=".write-probe-", dir=folder)
    except OSError as e:
        raise error(f"{key}: {path!r} cannot be written: making a file in {folder!r} fails "
                    f"({e.strerror or type(e).__name__})") from None
    os.close(handle)
    os.remove(probe)


def refuse_to_replace(paths: list[str], args: dict) -> None:
    """Stop with a ``ValueError`` when any of ``paths`` (the output files of ``out=``) exists, unless
    the command line says ``overwrite=1``: what a user made is never replaced unasked. A path that
    could not be written at all is refused too, with ``out`` named."""
    for path in paths:
        check_creatable(path, "out")
    overwrite = flag(args, "overwrite")
    existing = [str(p) for p in paths if os.path.exists(p)]
    if existing and not overwrite:
        verb = "exists" if len(existing) == 1 else "exist"
        raise ValueError(f"out: {', '.join(existing)} already {verb}; give another out= or overwrite=1")
