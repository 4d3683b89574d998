"""Writing the calibrator's outputs: diagnosis.json, calibrated.yaml (report.md: ``report.py``)."""

from __future__ import annotations

import json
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
