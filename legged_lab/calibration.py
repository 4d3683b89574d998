"""Calibrated physics for a robot: the ``calibrated.yaml`` that ``tools.calibrate`` writes.

Format (version 1)::

    format_version: "1"
    robot: go1
    effects:                       # exactly the ``effects`` entries of diagnosis.json
      - {type: coulomb_friction, joints: [FR_calf_joint], params: {FR_calf_joint: 0.9}}

Every value is absolute and SI, as in the calibrator contract (``docs/formats/calibration.md``).
The effect types, their validation and how they reach the model and the actuator are the effect
catalogue's (``legged_lab.effects``): the scene applies the model-level effects
(``apply_model_effects``) and the environment the actuator-level ones (``apply_actuator_effects``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from legged_lab.effects import (
    CalibrationError,
    actuator_effects,
    apply_actuator_effects,
    apply_model_effects,
    foot_geom_ids,
    payload_inertial,
    validate_effects,
)

FORMAT_VERSION = "1"

__all__ = ["FORMAT_VERSION", "CalibrationError", "actuator_effects", "apply_actuator_effects", "apply_model_effects",
           "foot_geom_ids", "load_calibration", "payload_inertial", "validate_effects", "write_calibration"]


def load_calibration(path: str | Path, robot) -> list[dict]:
    """Read and validate ``calibrated.yaml`` for ``robot``; returns its effects."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"{path}: no such calibration file")
    try:
        doc = yaml.safe_load(path.read_text())
    except UnicodeDecodeError:
        raise CalibrationError(f"{path}: not a text file; expected a YAML calibrated.yaml as tools.calibrate "
                               f"writes") from None
    except yaml.YAMLError as e:
        mark, problem = getattr(e, "problem_mark", None), getattr(e, "problem", None) or type(e).__name__
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise CalibrationError(f"{path}: not valid YAML{where}: {problem}") from None
    if not isinstance(doc, dict):
        raise CalibrationError(f"{path}: expected a mapping with format_version, robot, effects")
    if str(doc.get("format_version")) != FORMAT_VERSION:
        raise CalibrationError(f"{path}: field 'format_version': expected \"1\", got {doc.get('format_version')!r}")
    if doc.get("robot") != robot.name:
        raise CalibrationError(f"{path}: field 'robot': calibration is for {doc.get('robot')!r}, not {robot.name!r}")
    try:
        return validate_effects(doc.get("effects"), list(robot.joint_names))
    except CalibrationError as e:
        raise CalibrationError(f"{path}: field {e}") from None


def write_calibration(path: str | Path, robot_name: str, effects: list[dict]) -> None:
    """Write ``calibrated.yaml`` for ``robot_name`` with the contract effects ``effects``."""
    import yaml

    doc = {"format_version": FORMAT_VERSION, "robot": robot_name, "effects": _plain(effects)}
    Path(path).write_text(yaml.safe_dump(doc, sort_keys=False))


def _plain(x):
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_plain(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x
