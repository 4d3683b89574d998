"""Per-message checks, and the conversion of checked messages to float64 arrays.

Each check raises a :class:`~.errors._MsgError` that names the bad field; the reader adds the
file, topic and message index. The fast paths cover well-formed messages in a few dict
look-ups and one vectorised NumPy conversion; only a failure takes the slow path that finds
and names the first bad field or value.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from legged_lab.io.recording.errors import _describe, _MsgError
from legged_lab.io.recording.spec import _NS_PER_S, _VECTOR_PATHS

_NUM_TYPES = frozenset((float, int))  # bool is deliberately not a number here
_MISSING = object()  # field absent


def _get_path(msg: Any, path: Sequence[str]) -> Any:
    """Walk nested dicts; a missing field or a non-object parent is a _MsgError."""
    obj = msg
    for depth, key in enumerate(path):
        if type(obj) is not dict:
            raise _MsgError(".".join(path[:depth]), f"is {_describe(obj)}", "an object")
        obj = obj.get(key, _MISSING)
        if obj is _MISSING:
            raise _MsgError(".".join(path[: depth + 1]), "missing required field")
    return obj


def _stamp_ns(msg: dict, log_time: int) -> tuple[int, str]:
    """The message time in ns, and the field it came from (for error messages)."""
    try:  # the common, well-formed case in a few dict look-ups
        stamp = msg["header"]["stamp"]
        sec, nanosec = stamp["sec"], stamp["nanosec"]
        if type(sec) is int and type(nanosec) is int and 0 <= nanosec < _NS_PER_S:
            return sec * _NS_PER_S + nanosec, "header.stamp"
    except (KeyError, TypeError):
        pass
    header = msg.get("header", _MISSING)
    if header is _MISSING:
        return log_time, "log_time"
    stamp = _get_path(msg, ("header", "stamp"))
    if type(stamp) is not dict:
        raise _MsgError("header.stamp", f"is {_describe(stamp)}", "{'sec': int, 'nanosec': int}")
    sec = stamp.get("sec", _MISSING)
    nanosec = stamp.get("nanosec", _MISSING)
    for key, v in (("sec", sec), ("nanosec", nanosec)):
        if v is _MISSING:
            raise _MsgError(f"header.stamp.{key}", "missing required field", "an integer")
        if type(v) is not int:
            raise _MsgError(f"header.stamp.{key}", f"is {_describe(v)}", "an integer")
    raise _MsgError("header.stamp.nanosec", f"is {nanosec}", "0 <= nanosec < 1e9")


def _make_extractor(paths: Sequence[tuple[str, ...]]) -> Callable[[dict], list]:
    """A function msg -> [value at each path], fast for well-formed messages.

    Paths sharing a parent object are read from it in one go; any KeyError/TypeError sends
    the message through _get_path, which raises a _MsgError naming the bad field.
    """
    groups: list[tuple[tuple[str, ...], list[str]]] = []
    for path in paths:
        parent, key = path[:-1], path[-1]
        if groups and groups[-1][0] == parent:
            groups[-1][1].append(key)
        else:
            groups.append((parent, [key]))

    def extract(msg: dict) -> list:
        try:
            row: list = []
            for parent, keys in groups:
                obj = msg
                for k in parent:
                    obj = obj[k]
                row += [obj[k] for k in keys]
            return row
        except (KeyError, TypeError, IndexError):
            return [_get_path(msg, p) for p in paths]

    return extract


_EXTRACTORS = {key: _make_extractor(paths) for key, paths in _VECTOR_PATHS.items()}
_SEQ_TYPES = frozenset((list, tuple))


def _explain_joint_msg(msg: dict, fields: Sequence[str]) -> None:
    """Raise the _MsgError describing why a joint message is malformed."""
    names = msg.get("name", _MISSING)
    if names is _MISSING:
        raise _MsgError("name", "missing required field", "a list of joint names")
    if type(names) not in _SEQ_TYPES:
        raise _MsgError("name", f"is {_describe(names)}", "a list of joint names")
    n = len(names)
    for f in fields:
        v = msg.get(f, _MISSING)
        if v is _MISSING:
            raise _MsgError(f, "missing required field", f"a list of {n} numbers, one per name")
        if type(v) not in _SEQ_TYPES:
            raise _MsgError(f, f"is {_describe(v)}", "a list of numbers")
        if len(v) != n:
            raise _MsgError(f, f"has {len(v)} values but 'name' has {n} entries", "arrays of equal length")
    raise AssertionError("_explain_joint_msg called on a well-formed message")


def _fmt_ns(ns: int) -> str:
    sec, nsec = divmod(ns, _NS_PER_S)
    return f"{sec}.{nsec:09d} s"


def _ns_to_seconds(times_ns: list[int]) -> np.ndarray:
    """(T,) int ns -> (T,) float64 s; split sec/nsec so large epochs lose no more than needed."""
    t = np.asarray(times_ns, dtype=np.int64).reshape(-1)
    sec, nsec = np.divmod(t, _NS_PER_S)
    return sec.astype(np.float64) + nsec.astype(np.float64) * 1e-9


def _to_array(
    rows: list[Sequence[Any]], ncols: int, check_types: bool
) -> tuple[np.ndarray, dict[int, tuple[int, str]]]:
    """Rows of numbers -> ((T, ncols) float64, {row: (column, problem)} for the bad rows).

    The common case is one vectorised conversion and finiteness check; only if that fails do
    we look at elements one by one, to name the first bad one of each bad row. Bad rows are
    left as NaN in the array; the caller drops them or raises.
    """
    n = len(rows)
    arr = None
    if not check_types or set(map(type, itertools.chain.from_iterable(rows))) <= _NUM_TYPES:
        try:
            arr = np.array(rows, dtype=np.float64).reshape(n, ncols)
        except (TypeError, ValueError, OverflowError):
            arr = None  # e.g. an int too large for float64: find it below
    if arr is not None:
        finite = np.isfinite(arr)
        if finite.all():
            return arr, {}
        bad = {}
        for r in np.flatnonzero(~finite.all(axis=1)):
            c = int(np.flatnonzero(~finite[r])[0])
            v = arr[r, c]
            bad[int(r)] = (c, "is NaN" if np.isnan(v) else f"is {float(v)!r}")
        return arr, bad

    arr = np.full((n, ncols), np.nan)
    bad = {}
    for r, row in enumerate(rows):
        for c, v in enumerate(row):
            if type(v) not in _NUM_TYPES:
                bad[r] = (c, f"is {_describe(v)}")
                break
            try:
                fv = float(v)
            except OverflowError:
                bad[r] = (c, f"is {v!r}, out of float64 range")
                break
            if not math.isfinite(fv):
                bad[r] = (c, "is NaN" if math.isnan(fv) else f"is {fv!r}")
                break
        else:
            arr[r] = row
    return arr, bad


_FINITE = "a finite number (no NaN or inf)"
