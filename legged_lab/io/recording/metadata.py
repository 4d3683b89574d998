"""The recording metadata record: parsed and checked by the reader, built by the writer."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from legged_lab.io.recording.errors import RecordingError
from legged_lab.io.recording.spec import CONTROLS, FORMAT_VERSION, METADATA_NAME, SETUPS


def _parse_floats(path: str, md: dict[str, str], key: str, n: int, what: str) -> np.ndarray:
    where = f"metadata '{METADATA_NAME}'"
    text = md.get(key)
    if text is None:
        raise RecordingError(
            "missing required key for setup 'fixed_base'",
            path=path,
            where=where,
            field=key,
            expected=f'"{what}"',
        )
    try:
        vals = np.array([float(x) for x in text.split()], dtype=np.float64)
    except ValueError:
        vals = None
    if vals is None or vals.shape != (n,) or not np.isfinite(vals).all():
        raise RecordingError(
            f"is {text!r}",
            path=path,
            where=where,
            field=key,
            expected=f'{n} finite numbers separated by spaces, "{what}"',
        )
    return vals


def _parse_metadata(path: str, records: list[Any]) -> dict[str, Any]:
    where = f"metadata '{METADATA_NAME}'"
    mine = [m for m in records if m.name == METADATA_NAME]
    if not mine:
        raise RecordingError(
            f"missing metadata record '{METADATA_NAME}'"
            + (f" (found {sorted({m.name for m in records})})" if records else ""),
            path=path,
            expected="one MCAP metadata record with keys format_version, robot, setup, control",
        )
    if len(mine) > 1:
        raise RecordingError(
            f"{len(mine)} metadata records named '{METADATA_NAME}'", path=path, expected="one"
        )
    md = dict(mine[0].metadata)
    for key in ("format_version", "robot", "setup", "control"):
        if key not in md:
            raise RecordingError("missing required key", path=path, where=where, field=key)
    if md["format_version"] != FORMAT_VERSION:
        raise RecordingError(
            f"unsupported format version {md['format_version']!r}",
            path=path,
            where=where,
            field="format_version",
            expected=repr(FORMAT_VERSION),
        )
    if not md["robot"].strip():
        raise RecordingError("is empty", path=path, where=where, field="robot", expected="an asset name")
    if md["setup"] not in SETUPS:
        raise RecordingError(
            f"is {md['setup']!r}", path=path, where=where, field="setup", expected=f"one of {SETUPS}"
        )
    if md["control"] not in CONTROLS:
        raise RecordingError(
            f"is {md['control']!r}",
            path=path,
            where=where,
            field="control",
            expected=f"one of {CONTROLS}",
        )
    out: dict[str, Any] = {
        "robot": md["robot"],
        "setup": md["setup"],
        "control": md["control"],
        "description": md.get("description", ""),
        "base_pos": None,
        "base_quat": None,
    }
    # A floating-base recording may still carry a nominal base pose; fixed_base needs one.
    if md["setup"] == "fixed_base" or "base_pos" in md:
        out["base_pos"] = _parse_floats(path, md, "base_pos", 3, "x y z")
    if md["setup"] == "fixed_base" or "base_quat" in md:
        quat = _parse_floats(path, md, "base_quat", 4, "w x y z")
        if abs(np.linalg.norm(quat) - 1.0) > 1e-3:
            raise RecordingError(
                f"is {md['base_quat']!r}, norm {np.linalg.norm(quat):.6g}",
                path=path,
                where=where,
                field="base_quat",
                expected="a unit quaternion w x y z",
            )
        out["base_quat"] = quat
    return out


def _fmt_floats(v: np.ndarray) -> str:
    """Space-separated floats that parse back to the same float64 (repr is exact)."""
    return " ".join(repr(float(x)) for x in v)


def _metadata_record(
    robot: str,
    setup: str,
    control: str,
    base_pos: Sequence[float] | np.ndarray | None,
    base_quat: Sequence[float] | np.ndarray | None,
    description: str,
) -> dict[str, str]:
    """The metadata record the writer adds; raises ValueError for a bad or missing base pose.

    ``robot``, ``setup`` and ``control`` must already be checked.
    """
    md = {
        "format_version": FORMAT_VERSION,
        "robot": robot,
        "setup": setup,
        "control": control,
    }
    for key, value, n in (("base_pos", base_pos, 3), ("base_quat", base_quat, 4)):
        if value is None:
            if setup == "fixed_base":
                raise ValueError(f"setup 'fixed_base' needs {key}")
            continue
        v = np.asarray(value, dtype=np.float64).reshape(-1)
        if v.shape != (n,) or not np.isfinite(v).all():
            raise ValueError(f"{key} must be {n} finite numbers, got {value!r}")
        if key == "base_quat" and abs(np.linalg.norm(v) - 1.0) > 1e-3:
            raise ValueError(f"base_quat must be a unit quaternion w x y z, got {value!r}")
        md[key] = _fmt_floats(v)
    if description:
        md["description"] = str(description)
    return md
