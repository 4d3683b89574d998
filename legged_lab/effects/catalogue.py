"""The effect catalogue: every effect type of the calibrator contract, with its parameters, their
SI units and valid ranges, and where the effect acts.

This table is the one definition of the effect types. An effect the calibrator discovers outside
the table carries its own name and follows the one generic law of ``effects.correction`` (a joint
torque over named terms), which ``validate_effects`` recognizes by its ``params`` keys. ``legged_lab.calibration`` loads
``calibrated.yaml`` through it, ``tools.calibrate`` builds its candidates from it (the fitter adds
only its search bounds), and it follows the contract's "Effect types" table
(``docs/formats/calibration.md``) exactly.

Where an effect acts (``EffectType.place``):

* ``"model"``: a MuJoCo model property. ``effects.model`` writes it into the ``MjSpec`` when a scene
  is built (training) or into the per-world fields of a ``Simulation`` (the calibrator's candidates).
* ``"actuator"``: a per-joint parameter of ``legged_lab.actuators.JointActuator`` (its ``params``
  key is the parameter's ``field``) or the actuator's per-joint delay (``effects.actuator``).

A parameter's ``field`` names the attribute of ``ModelParams`` (``effects.params``) it sets; for the
per-joint model effects this is also the MuJoCo joint attribute (``frictionloss``, ``damping``,
``armature``), and for the per-joint actuator effects the ``JointActuator.params`` key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from legged_lab.effects.correction import REFERENCE_KEY, TERM_KEYS, is_torque_correction, validate_correction


class CalibrationError(ValueError):
    """A calibrated.yaml (or an effect list) that does not follow the format; names file and field."""


@dataclass(frozen=True)
class Param:
    """One parameter of an effect type, as the contract writes it."""

    name: str
    """Key in the contract's ``params`` (inside a joint's entry when the effect has several per joint)."""
    unit: str
    """SI unit ("1" for a ratio or coefficient)."""
    field: str
    """The ``ModelParams`` attribute it sets (see the module docstring)."""
    domain: str = "finite"
    """Valid values: "finite", "nonnegative" (>= 0) or "positive" (> 0)."""
    size: int = 1
    """1: a number; 3: a vector [x, y, z]."""
    whole_steps: bool = False
    """The simulation realizes the value in whole physics steps (a time)."""


@dataclass(frozen=True)
class EffectType:
    """One row of the contract's effect table."""

    name: str
    joints: str
    """"required": ``joints`` names the affected joints and ``params`` is ``{joint: value}`` (or
    ``{joint: {param: value}}`` for several parameters); "optional": the affected joints, or ``[]``
    for all, with global ``params``; "none": ``[]``, the effect acts on the whole robot."""
    params: tuple[Param, ...]
    place: str
    """"model" or "actuator"."""
    law: str
    """What the effect does, in the contract's words."""

    @property
    def per_joint(self) -> bool:
        """True where ``params`` is keyed by joint."""
        return self.joints == "required"

    @property
    def flat_names(self) -> tuple[str, ...]:
        """Names of the entries of the flat value vector (``effects.params``), per joint for a
        per-joint effect, else for the whole effect: a vector parameter gives ``name_x`` ... ."""
        names: list[str] = []
        for p in self.params:
            names += [p.name] if p.size == 1 else [f"{p.name}_{a}" for a in "xyz"[: p.size]]
        return tuple(names)


EFFECT_TYPES: dict[str, EffectType] = {e.name: e for e in [
    EffectType("coulomb_friction", "required", (Param("frictionloss", "N·m", "frictionloss", "nonnegative"),),
               "model", "dry friction torque, as MuJoCo joint frictionloss"),
    EffectType("viscous_damping", "required", (Param("damping", "N·m·s/rad", "damping", "nonnegative"),),
               "model", "viscous joint damping, the linear term of MuJoCo joint damping"),
    EffectType("armature", "required", (Param("armature", "kg·m²", "armature", "nonnegative"),),
               "model", "reflected rotor inertia, as MuJoCo joint armature"),
    EffectType("backlash", "required", (Param("backlash", "rad", "backlash", "nonnegative"),),
               "actuator", "full width of the gear dead band between motor and joint"),
    EffectType("encoder_offset", "required", (Param("encoder_offset", "rad", "encoder_offset"),),
               "actuator", "measured = true + offset"),
    EffectType("motor_strength", "required", (Param("motor_strength", "1", "motor_strength", "nonnegative"),),
               "actuator", "delivered over commanded torque"),
    EffectType("torque_speed_limit", "required",
               (Param("stall_torque", "N·m", "stall_torque", "positive"),
                Param("no_load_speed", "rad/s", "no_load_speed", "positive")),
               "actuator", "torque limit stall_torque * (1 - abs(qd) / no_load_speed)"),
    EffectType("actuator_latency", "optional",
               (Param("latency", "s", "delay_steps", "nonnegative", whole_steps=True),),
               "actuator", "time from a command being sent to the driver acting on it"),
    EffectType("pd_gain_scale", "none", (Param("kp", "1", "kp_scale"), Param("kd", "1", "kd_scale")),
               "actuator", "effective over commanded PD gains"),
    EffectType("payload", "none", (Param("mass", "kg", "payload_mass"), Param("com", "m", "payload_com", size=3)),
               "model", "added mass on the base, its centre of mass in the base frame"),
    EffectType("foot_friction", "none", (Param("mu", "1", "foot_mu", "positive"),),
               "model", "sliding friction coefficient of the feet"),
]}
"""Effect type name -> ``EffectType``, in the contract's order (the calibrator screens in this order)."""

MODEL_TYPES = tuple(n for n, e in EFFECT_TYPES.items() if e.place == "model")
ACTUATOR_TYPES = tuple(n for n, e in EFFECT_TYPES.items() if e.place == "actuator")


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise CalibrationError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def _value(v: Any, p: Param, where: str, label: str) -> float | list[float]:
    """``v`` checked against ``p``'s size and domain, as float(s)."""
    if p.size > 1:
        if not isinstance(v, (list, tuple)) or len(v) != p.size:
            raise CalibrationError(f"{where}: expected [x, y, z]")
        return [_number(c, where) for c in v]
    x = _number(v, where)
    if p.domain == "nonnegative" and x < 0:
        raise CalibrationError(f"{where}: {label} must be >= 0{' s' if p.unit == 's' else ''}, got {x}")
    if p.domain == "positive" and x <= 0:
        raise CalibrationError(f"{where}: {label} must be > 0, got {x}")
    return x


def _expect_keys(got: Any, names: list[str], where: str) -> None:
    if not isinstance(got, dict) or set(got) != set(names):
        raise CalibrationError(f"{where}: expected {{{', '.join(names)}}}")


def _params(et: EffectType, joints: list, params: dict, w: str) -> dict[str, Any]:
    """Normalized copy of one effect's ``params`` (floats, lists)."""
    names = [p.name for p in et.params]
    if not et.per_joint:
        _expect_keys(params, names, f"{w}.params")
        return {p.name: _value(params[p.name], p, f"{w}.params.{p.name}", p.name) for p in et.params}
    if not joints:
        raise CalibrationError(f"{w}.joints: {et.name} needs at least one joint")
    if set(params) != set(joints):
        raise CalibrationError(f"{w}.params: keys {sorted(params)} must be the joints {sorted(joints)}")
    out: dict[str, Any] = {}
    for j in joints:
        if len(et.params) == 1:
            out[j] = _value(params[j], et.params[0], f"{w}.params.{j}", et.name)
        else:
            _expect_keys(params[j], names, f"{w}.params.{j}")
            out[j] = {p.name: _value(params[j][p.name], p, f"{w}.params.{j}.{p.name}", p.name) for p in et.params}
    return out


def validate_effects(effects: Any, joint_names: list[str], where: str = "effects") -> list[dict]:
    """Check a list of contract effects against the catalogue; returns normalized copies (floats,
    lists) or raises ``CalibrationError`` naming the field."""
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
        typ, joints, params = e["type"], e["joints"], e["params"]
        if not isinstance(joints, list) or any(j not in joint_names for j in joints):
            raise CalibrationError(f"{w}.joints: expected a list of joint names of the robot, got {joints!r}")
        if not isinstance(params, dict):
            raise CalibrationError(f"{w}.params: expected a mapping")
        if typ not in EFFECT_TYPES:
            if not isinstance(typ, str) or not is_torque_correction(e):
                raise CalibrationError(
                    f"{w}.type: unknown effect {typ!r}; known: {', '.join(EFFECT_TYPES)}, or a discovered type "
                    f"whose params are {{joint: {{key: value}}}} with keys among {', '.join(TERM_KEYS)}, "
                    f"{REFERENCE_KEY}")
            out.append({"type": typ, "joints": list(joints),
                        "params": validate_correction(e, joint_names, w, CalibrationError)})
            continue
        et = EFFECT_TYPES[typ]
        p = _params(et, joints, params, w)
        if et.joints == "none" and joints:
            raise CalibrationError(f"{w}.joints: {typ} acts on the whole robot; expected []")
        out.append({"type": typ, "joints": list(joints), "params": p})
    return out
