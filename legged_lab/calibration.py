"""Calibrated physics for a robot: the ``calibrated.yaml`` that ``tools.calibrate`` writes.

Format (version 1)::

    format_version: "1"
    robot: go1
    effects:                       # exactly the ``effects`` entries of diagnosis.json
      - {type: coulomb_friction, joints: [FR_calf_joint], params: {FR_calf_joint: 0.9}}

Model-level effects change the MjSpec when the scene is built (``apply_model_effects``):
``coulomb_friction`` -> joint ``frictionloss``, ``viscous_damping`` -> joint ``damping``,
``armature`` -> joint ``armature``, ``payload`` -> base body mass / COM / inertia,
``foot_friction`` -> sliding friction of the foot geoms. Actuator-level effects become per-joint
values of ``JointActuator.params`` (``actuator_effects``). Every value is absolute and SI, as in
the calibrator contract (``shared/specs/calibration.md``).

The payload and foot formulas live here (``payload_inertial``, ``foot_geom_ids``) so that the
calibrator's batched fitter and the training scene use one implementation.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

FORMAT_VERSION = "1"

PER_JOINT_TYPES = ("coulomb_friction", "viscous_damping", "armature", "backlash", "encoder_offset",
                   "motor_strength", "torque_speed_limit")
GLOBAL_TYPES = ("actuator_latency", "pd_gain_scale", "payload", "foot_friction")
EFFECT_TYPES = PER_JOINT_TYPES + GLOBAL_TYPES
MODEL_TYPES = ("coulomb_friction", "viscous_damping", "armature", "payload", "foot_friction")
ACTUATOR_TYPES = ("backlash", "encoder_offset", "motor_strength", "torque_speed_limit", "actuator_latency",
                  "pd_gain_scale")


class CalibrationError(ValueError):
    """A calibrated.yaml (or an effect list) that does not follow the format; names file and field."""


def _num(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise CalibrationError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def validate_effects(effects: Any, joint_names: list[str], where: str = "effects") -> list[dict]:
    """Check a list of contract effects; returns normalized copies (floats, lists)."""
    if not isinstance(effects, list):
        raise CalibrationError(f"{where}: expected a list, got {type(effects).__name__}")
    out = []
    for i, e in enumerate(effects):
        w = f"{where}[{i}]"
        if not isinstance(e, dict):
            raise CalibrationError(f"{w}: expected a mapping with type, joints, params")
        for key in ("type", "joints", "params"):
            if key not in e:
                raise CalibrationError(f"{w}: missing field {key!r}")
        typ = e["type"]
        if typ not in EFFECT_TYPES:
            raise CalibrationError(f"{w}.type: unknown effect {typ!r}; known: {', '.join(EFFECT_TYPES)}")
        joints = e["joints"]
        if not isinstance(joints, list) or any(j not in joint_names for j in joints):
            raise CalibrationError(f"{w}.joints: expected a list of joint names of the robot, got {joints!r}")
        params = e["params"]
        if not isinstance(params, dict):
            raise CalibrationError(f"{w}.params: expected a mapping")
        p: dict[str, Any] = {}
        if typ in PER_JOINT_TYPES:
            if not joints:
                raise CalibrationError(f"{w}.joints: {typ} needs at least one joint")
            if set(params) != set(joints):
                raise CalibrationError(f"{w}.params: keys {sorted(params)} must be the joints {sorted(joints)}")
            for j in joints:
                if typ == "torque_speed_limit":
                    v = params[j]
                    if not isinstance(v, dict) or set(v) != {"stall_torque", "no_load_speed"}:
                        raise CalibrationError(f"{w}.params.{j}: expected {{stall_torque, no_load_speed}}")
                    st = _num(v["stall_torque"], f"{w}.params.{j}.stall_torque")
                    nl = _num(v["no_load_speed"], f"{w}.params.{j}.no_load_speed")
                    if st <= 0 or nl <= 0:
                        raise CalibrationError(f"{w}.params.{j}: stall_torque and no_load_speed must be > 0")
                    p[j] = {"stall_torque": st, "no_load_speed": nl}
                else:
                    v = _num(params[j], f"{w}.params.{j}")
                    if typ not in ("encoder_offset",) and v < 0:
                        raise CalibrationError(f"{w}.params.{j}: {typ} must be >= 0, got {v}")
                    p[j] = v
        elif typ == "actuator_latency":
            if set(params) != {"latency"}:
                raise CalibrationError(f"{w}.params: expected {{latency}}")
            p["latency"] = _num(params["latency"], f"{w}.params.latency")
            if p["latency"] < 0:
                raise CalibrationError(f"{w}.params.latency: must be >= 0 s")
        elif typ == "pd_gain_scale":
            if set(params) != {"kp", "kd"}:
                raise CalibrationError(f"{w}.params: expected {{kp, kd}}")
            p = {k: _num(params[k], f"{w}.params.{k}") for k in ("kp", "kd")}
        elif typ == "payload":
            if set(params) != {"mass", "com"}:
                raise CalibrationError(f"{w}.params: expected {{mass, com}}")
            p["mass"] = _num(params["mass"], f"{w}.params.mass")
            com = params["com"]
            if not isinstance(com, (list, tuple)) or len(com) != 3:
                raise CalibrationError(f"{w}.params.com: expected [x, y, z]")
            p["com"] = [_num(c, f"{w}.params.com") for c in com]
        elif typ == "foot_friction":
            if set(params) != {"mu"}:
                raise CalibrationError(f"{w}.params: expected {{mu}}")
            p["mu"] = _num(params["mu"], f"{w}.params.mu")
            if p["mu"] <= 0:
                raise CalibrationError(f"{w}.params.mu: must be > 0")
        if typ in ("actuator_latency",) or typ in PER_JOINT_TYPES:
            pass
        elif joints:
            raise CalibrationError(f"{w}.joints: {typ} acts on the whole robot; expected []")
        out.append({"type": typ, "joints": list(joints), "params": p})
    return out


def load_calibration(path: str | Path, robot) -> list[dict]:
    """Read and validate ``calibrated.yaml`` for ``robot``; returns its effects."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"{path}: no such calibration file")
    try:
        doc = yaml.safe_load(path.read_text())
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


# -- the shared formulas -----------------------------------------------------------------------
def payload_inertial(mass0: float, ipos0, iquat0, inertia0, mass: float, com) -> tuple[float, np.ndarray, np.ndarray]:
    """Base body inertial after adding a point ``mass`` (kg) at ``com`` (base frame, m).

    Returns ``(mass, ipos, diag inertia)``; the inertia adds the point mass's parallel-axis terms
    on the diagonal of the body's principal frame (off-diagonal terms are dropped).
    """
    ipos0, com, inertia0 = np.asarray(ipos0, float), np.asarray(com, float), np.asarray(inertia0, float)
    m = mass0 + mass
    ipos = (mass0 * ipos0 + mass * com) / m if m > 0 else ipos0
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(iquat0, float))
    rot = rot.reshape(3, 3)  # principal frame -> body frame
    inertia = inertia0.copy()
    for point, pm in ((ipos0, mass0), (com, mass)):
        r = rot.T @ (point - ipos)
        inertia += pm * (r @ r - r * r)
    return m, ipos, inertia


def foot_geom_ids(model: mujoco.MjModel, robot) -> list[int]:
    """Geoms that are the feet: the contact geoms of ``robot.foot_bodies`` that are spheres (the
    foot pads), or all their collision geoms if none is a sphere."""
    ids = []
    for name in robot.foot_bodies:
        b = model.body(name).id
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b and model.geom_contype[g] | model.geom_conaffinity[g]]
        spheres = [g for g in geoms if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
        ids += spheres or geoms
    return ids


def apply_model_effects(spec: mujoco.MjSpec, robot, effects: list[dict]) -> None:
    """Write the model-level effects into ``spec`` (joint friction/damping/armature, payload, foot mu)."""
    for e in effects:
        typ, p = e["type"], e["params"]
        if typ in ("coulomb_friction", "viscous_damping", "armature"):
            attr = {"coulomb_friction": "frictionloss", "viscous_damping": "damping", "armature": "armature"}[typ]
            for j in e["joints"]:
                joint = spec.joint(j)
                if attr == "damping":
                    # MuJoCo 4 keeps joint damping as a polynomial [linear, quadratic, cubic];
                    # the calibrated viscous coefficient is the linear term.
                    damping = np.array(joint.damping, dtype=float)
                    damping[0] = float(p[j])
                    joint.damping = damping
                else:
                    setattr(joint, attr, float(p[j]))
        elif typ == "payload":
            body = spec.body(robot.base_body)
            model = spec.compile()
            b = model.body(robot.base_body).id
            m, ipos, inertia = payload_inertial(model.body_mass[b], model.body_ipos[b], model.body_iquat[b],
                                                model.body_inertia[b], p["mass"], p["com"])
            body.explicitinertial = True
            body.mass = float(m)
            body.ipos = ipos
            body.iquat = model.body_iquat[b].copy()
            body.inertia = inertia
            body.fullinertia = np.full(6, np.nan)
        elif typ == "foot_friction":
            model = spec.compile()
            for g in foot_geom_ids(model, robot):
                geom = spec.geom(model.geom(g).name) if model.geom(g).name else None
                if geom is None:
                    raise CalibrationError(f"foot_friction: foot geom {g} of robot {robot.name!r} has no name")
                fr = np.array(geom.friction, dtype=float)
                fr[0] = float(p["mu"])
                geom.friction = fr


def actuator_effects(effects: list[dict], joint_names: list[str], dt: float = 0.002) -> dict[str, Any]:
    """Per-joint values for ``JointActuator`` from the actuator-level effects.

    Returns a dict with any of ``backlash``, ``encoder_offset``, ``motor_strength``, ``stall_torque``,
    ``no_load_speed`` (lists over ``joint_names``, NaN where the effect leaves the joint nominal),
    ``kp_scale``, ``kd_scale`` (floats) and ``delay_steps`` (list of ints, physics steps of ``dt``).
    """
    J = len(joint_names)
    idx = {n: i for i, n in enumerate(joint_names)}
    out: dict[str, Any] = {}

    def arr(key):
        return out.setdefault(key, [math.nan] * J)

    for e in effects:
        typ, p = e["type"], e["params"]
        if typ in ("backlash", "encoder_offset", "motor_strength"):
            a = arr(typ)
            for j in e["joints"]:
                a[idx[j]] = float(p[j])
        elif typ == "torque_speed_limit":
            st, nl = arr("stall_torque"), arr("no_load_speed")
            for j in e["joints"]:
                st[idx[j]] = float(p[j]["stall_torque"])
                nl[idx[j]] = float(p[j]["no_load_speed"])
        elif typ == "actuator_latency":
            steps = int(round(float(p["latency"]) / dt))
            d = out.setdefault("delay_steps", [0] * J)
            for j in e["joints"] or joint_names:
                d[idx[j]] = steps
        elif typ == "pd_gain_scale":
            out["kp_scale"], out["kd_scale"] = float(p["kp"]), float(p["kd"])
    return out


def apply_actuator_effects(actuator, effects: list[dict], joint_names: list[str], dt: float = 0.002) -> None:
    """Set a ``JointActuator``'s per-joint parameters from the actuator-level effects (all worlds)."""
    import torch

    vals = actuator_effects(effects, joint_names, dt)
    # the gear-play lag integrates over the simulation's physics step
    actuator.params["backlash_dt"].fill_(dt)
    for key in ("backlash", "encoder_offset", "motor_strength", "stall_torque", "no_load_speed"):
        if key in vals:
            v = torch.tensor(vals[key], dtype=torch.float32, device=actuator.device)
            keep = torch.isnan(v)
            actuator.params[key].copy_(torch.where(keep, actuator.params[key], v.expand_as(actuator.params[key])))
    for key in ("kp_scale", "kd_scale"):
        if key in vals:
            actuator.params[key].fill_(vals[key])
    if "delay_steps" in vals:
        actuator.set_joint_delay(torch.tensor(vals["delay_steps"], device=actuator.device))
