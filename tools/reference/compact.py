"""Compact copy of a reference dataset: only the fields a user reads, stored losslessly and small.

A full dataset (``dataset.save``) holds every logged field, several of them exact column copies
of others (``qpos`` holds ``base_pos``, ``base_quat`` and ``joint_pos``; ``qvel`` holds
``base_ang_vel_b`` and ``joint_vel``), in a plain compressed .npz. A compact copy keeps the chosen
fields only and

* stores a field that is an exact column copy of another kept field as its column indices, and
  rebuilds it at load (``joint_pos = qpos[:, columns]``);
* stores each float32 field as the time differences of its bit patterns (int32, wrapping), split
  into byte planes and LZMA-compressed: smooth 100 Hz signals change little from row to row, so
  the high bytes compress to almost nothing. Decoding inverts each step exactly (bit-identical).

The .npz member ``__compact__`` (JSON as uint8) describes the encoding; ``is_compact`` tells the
two kinds apart and ``decode`` gives back ``{field: array}``. The JSON sidecar is the full
dataset's, unchanged.
"""

from __future__ import annotations

import json
import lzma
from pathlib import Path

import numpy as np

from .fields import FIELDS

MARKER = "__compact__"
CODEC = "int32-delta-byteplanes-lzma"
_LZMA_PRESET = 9 | lzma.PRESET_EXTREME


def pack_float32(a: np.ndarray) -> np.ndarray:
    """uint8 stream of a float32 array (T, ...): the per-column time deltas of its bit patterns."""
    bits = np.ascontiguousarray(a.reshape(len(a), -1).T).view(np.int32)  # (columns, T)
    delta = np.diff(bits, axis=1, prepend=np.zeros((bits.shape[0], 1), np.int32))  # wraps, exactly invertible
    planes = np.ascontiguousarray(delta.view(np.uint8).reshape(*delta.shape, 4).transpose(2, 0, 1))
    return np.frombuffer(lzma.compress(planes.tobytes(), preset=_LZMA_PRESET), dtype=np.uint8)


def unpack_float32(blob: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """The float32 array of ``shape`` (T, ...) that ``pack_float32`` encoded in ``blob``."""
    t, columns = shape[0], int(np.prod(shape[1:], dtype=np.int64))
    planes = np.frombuffer(lzma.decompress(blob.tobytes()), dtype=np.uint8).reshape(4, columns, t)
    delta = np.ascontiguousarray(planes.transpose(1, 2, 0)).view(np.int32)[..., 0]
    bits = np.cumsum(delta, axis=1, dtype=np.int32)
    return np.ascontiguousarray(bits.view(np.float32).T).reshape(shape)


def column_copy(value: np.ndarray, source: np.ndarray) -> list[int] | None:
    """Columns c of ``source`` (T, k) with ``value.reshape(T, -1)[:, i] == source[:, c[i]]``
    bitwise for every i, or None when ``value`` is not such a copy."""
    v, s = value.reshape(len(value), -1), source.reshape(len(source), -1)
    if v.dtype != s.dtype or len(v) != len(s):
        return None
    columns = []
    for i in range(v.shape[1]):
        match = [c for c in range(s.shape[1]) if v[:, i].tobytes() == s[:, c].tobytes()]
        if not match:
            return None
        columns.append(match[0])
    return columns


def encode(arrays: dict[str, np.ndarray], fields: list[str], copy_sources: tuple[str, ...] = ("qpos", "qvel")) -> dict[str, np.ndarray]:
    """The .npz members of the compact copy of ``arrays`` restricted to ``fields``."""
    missing = [k for k in fields if k not in arrays]
    if missing:
        raise ValueError(f"compact: the dataset lacks the fields {missing}")
    sources = [s for s in copy_sources if s in fields]
    layout: dict[str, dict] = {}
    members: dict[str, np.ndarray] = {}
    for name in fields:
        a = np.asarray(arrays[name])
        entry = {"shape": list(a.shape), "dtype": a.dtype.str}
        columns = None
        if name not in sources:
            columns = next(((s, c) for s in sources if (c := column_copy(a, arrays[s])) is not None), None)
        if columns is not None:
            entry["copy_of"], entry["columns"] = columns
        elif a.dtype == np.float32:
            entry["codec"] = CODEC
            members[name] = pack_float32(a)
        else:
            members[name] = a
        layout[name] = entry
    members[MARKER] = np.frombuffer(json.dumps({"fields": layout}).encode(), dtype=np.uint8)
    return members


def is_compact(files: list[str]) -> bool:
    return MARKER in files


def decode(members: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``{field: array}`` of a compact copy's .npz members (``encode``'s inverse); a ``ValueError``
    when they are not what ``encode`` writes."""
    try:
        return _decode(members)
    except (KeyError, TypeError, lzma.LZMAError) as e:
        raise ValueError(f"compact dataset: a member is missing or corrupt ({type(e).__name__}: {e})") from None


def _decode(members: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    layout = json.loads(members[MARKER].tobytes())["fields"]
    out: dict[str, np.ndarray] = {}
    for name, entry in layout.items():
        if "copy_of" in entry:
            continue
        if entry.get("codec") == CODEC:
            out[name] = unpack_float32(members[name], tuple(entry["shape"]))
        elif "codec" in entry:
            raise ValueError(f"compact dataset: field {name!r} has the unknown codec {entry['codec']!r}")
        else:
            out[name] = members[name]
    for name, entry in layout.items():
        if "copy_of" in entry:
            source = out[entry["copy_of"]]
            out[name] = source.reshape(len(source), -1)[:, entry["columns"]].reshape(entry["shape"])
    return out


def save(path: str | Path, arrays: dict[str, np.ndarray], fields: list[str]) -> Path:
    """Write the compact copy's ``PATH.npz``."""
    from .dataset import paths

    unknown = [k for k in fields if k not in FIELDS]
    if unknown:
        raise ValueError(f"compact: {unknown} are not dataset fields (known: {sorted(FIELDS)})")
    npz = paths(path)[0]
    npz.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(npz, **encode(arrays, fields))
    return npz
