"""Writing the calibrator's outputs: diagnosis.json, calibrated.yaml (report.md: ``report.py``).

A rerun into the folder of an earlier run replaces that run's outputs: the fixed names are
overwritten, and its figures (``FIGURE_PATTERNS``), whose names depend on the joints it showed,
are removed first, so that every figure beside the new report is the new run's. Figures are
removed only from a folder that holds a ``diagnosis.json``, that is, one that a run wrote to;
other files there are left as they are.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

from legged_lab.calibration import write_calibration
from legged_lab.utils.cli_args import check_creatable

FIGURE_PATTERNS = ("gap_per_joint.png", "traces_*.png")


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


def check_out_dir(path: str | os.PathLike, error: type[ValueError]) -> None:
    """An ``error`` naming ``--out`` unless a file can really be written in the folder ``path``:
    ``check_creatable``, then a probe file made and removed there (``os.access`` says yes to
    places such as /proc that take no new file). Folders made for the probe are removed again."""
    check_creatable(path, "--out", folder=True, error=error)
    path = os.path.abspath(path)
    made, d = [], path
    while not os.path.exists(d):
        made.append(d)
        d = os.path.dirname(d)
    try:
        os.makedirs(path, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".calibrate-probe-"):
            pass
    except OSError as e:
        raise error(f"--out: cannot write in {path!r} ({e.strerror or e}); expected a folder that can be "
                    "written") from None
    finally:
        for folder in made:  # deepest first
            try:
                os.rmdir(folder)
            except OSError:
                break


def remove_previous_figures(out: Path) -> list[Path]:
    """Remove the figures of an earlier run from ``out`` (see the module docstring); returns them."""
    if not (out / "diagnosis.json").is_file():
        return []
    removed = [p for pattern in FIGURE_PATTERNS for p in sorted(out.glob(pattern)) if p.is_file()]
    for p in removed:
        p.unlink()
    return removed


def write_outputs(result, out_dir: str | Path) -> dict[str, Path]:
    from .report import write_report

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    remove_previous_figures(out)
    d = result.diagnosis
    paths = {"diagnosis": out / "diagnosis.json", "calibrated": out / "calibrated.yaml"}
    paths["diagnosis"].write_text(json.dumps(_plain(d), indent=2))
    effects = [{k: e[k] for k in ("type", "joints", "params")} for e in d["effects"]]
    write_calibration(paths["calibrated"], d["robot"], _plain(effects))
    paths["report"] = write_report(result, out)
    return paths
