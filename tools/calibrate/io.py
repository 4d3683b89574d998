"""Writing the calibrator's outputs: diagnosis.json, calibrated.yaml (report.md: ``report.py``)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from legged_lab.calibration import write_calibration


def _plain(x):
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_plain(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


def check_out_dir(out_dir: str | Path, error: type[Exception]) -> None:
    """Refuses an ``--out`` that cannot become a folder, as ``error``, before the minutes of fitting
    rather than with a traceback after them. Creates nothing, so bad input leaves no empty folder."""
    out = Path(out_dir).absolute()
    if out.exists() and not out.is_dir():
        raise error(f"--out: {str(out_dir)!r} is a file; expected a folder for diagnosis.json, calibrated.yaml "
                    f"and report.md")
    base = out
    while not base.exists():
        base = base.parent
    if not base.is_dir():
        raise error(f"--out: {str(base)!r} is a file, so {str(out_dir)!r} cannot be created as a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise error(f"--out: no permission to write in {str(base)!r}")


def write_outputs(result, out_dir: str | Path) -> dict[str, Path]:
    from .report import write_report

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    d = result.diagnosis
    paths = {"diagnosis": out / "diagnosis.json", "calibrated": out / "calibrated.yaml"}
    paths["diagnosis"].write_text(json.dumps(_plain(d), indent=2))
    effects = [{k: e[k] for k in ("type", "joints", "params")} for e in d["effects"]]
    write_calibration(paths["calibrated"], d["robot"], _plain(effects))
    paths["report"] = write_report(result, out)
    return paths
