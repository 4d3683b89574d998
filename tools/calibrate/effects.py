"""The effect library: every effect type of the contract as a candidate the replay can apply.

A candidate model is a ``ModelParams``: the absolute value of every physical parameter the
calibrator can change, per joint (J,) or global. The replay maps it onto the same places
training uses: MuJoCo joint ``frictionloss``/``damping``/``armature``, base body inertial, foot
geom friction (per-world Simulation fields) and ``JointActuator.params`` / per-joint delay.

An ``EffectType`` knows its parameters per joint (or globally), their bounds (for the fitter, in
a normalized [0, 1] coordinate, log-scaled where the range spans decades), how to write values
into a ``ModelParams``, how to express them in the contract's json form, and which localized
mismatch signatures suggest it.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

DT = 0.002


@dataclass
class ModelParams:
    """Absolute physical parameters of one candidate model (SI units)."""

    frictionloss: np.ndarray
    damping: np.ndarray
    armature: np.ndarray
    backlash: np.ndarray
    encoder_offset: np.ndarray
    motor_strength: np.ndarray
    stall_torque: np.ndarray
    no_load_speed: np.ndarray
    delay_steps: np.ndarray  # int, physics steps, per joint
    kp_scale: float = 1.0
    kd_scale: float = 1.0
    payload_mass: float = 0.0
    payload_com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    foot_mu: float | None = None  # None: the model's own

    def copy(self) -> ModelParams:
        return copy.deepcopy(self)


@dataclass(frozen=True)
class Bound:
    lo: float
    hi: float
    log: bool = False

    def to_unit(self, v):
        v = np.clip(v, self.lo, self.hi)
        if self.log:
            return (np.log(v) - math.log(self.lo)) / (math.log(self.hi) - math.log(self.lo))
        return (v - self.lo) / (self.hi - self.lo)

    def from_unit(self, u):
        u = np.clip(u, 0.0, 1.0)
        if self.log:
            return np.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo)))
        return self.lo + u * (self.hi - self.lo)


@dataclass(frozen=True)
class EffectType:
    name: str
    per_joint: bool
    params: tuple[str, ...]          # parameter names per joint (per_joint) or global
    bounds: tuple[Bound, ...]
    signature: str                   # plain words: where its mismatch shows
    regimes: tuple[str, ...] = ()    # localization regimes that suggest it
    floating_only: bool = False
    integer_steps: bool = False      # latency: whole physics steps

    def n_params(self, joints: list[str]) -> int:
        return len(self.params) * (len(joints) if self.per_joint else 1)


EFFECTS: dict[str, EffectType] = {e.name: e for e in [
    EffectType("coulomb_friction", True, ("frictionloss",), (Bound(0.0, 3.0),),
               "a torque-independent lag at velocity reversals and a dead zone in slow tracking",
               ("velocity reversals", "low speed")),
    EffectType("viscous_damping", True, ("damping",), (Bound(0.05, 10.0, log=True),),
               "a tracking lag and effort error that grow with joint speed", ("high speed",)),
    EffectType("armature", True, ("armature",), (Bound(0.002, 0.1, log=True),),
               "errors that grow with joint acceleration (overshoot and ringing after steps)", ("high speed",)),
    EffectType("backlash", True, ("backlash",), (Bound(0.0, 0.12),),
               "a position offset that flips with the torque sign", ("torque sign", "velocity reversals")),
    EffectType("encoder_offset", True, ("encoder_offset",), (Bound(-0.12, 0.12),),
               "a constant position bias: the gravity torque at rest does not match the measured pose",
               ("low speed",)),
    EffectType("motor_strength", True, ("motor_strength",), (Bound(0.4, 1.3),),
               "delivered effort a constant fraction of the PD law's torque", ("torque sign",)),
    EffectType("torque_speed_limit", True, ("stall_torque", "no_load_speed"),
               (Bound(5.0, 45.0), Bound(4.0, 60.0, log=True)),
               "effort clipped at high speed, falling off linearly with speed", ("high speed",)),
    EffectType("actuator_latency", False, ("latency",), (Bound(0.0, 0.03),),
               "a constant time lag of the response behind the commands", ("high speed",), integer_steps=True),
    EffectType("pd_gain_scale", False, ("kp", "kd"), (Bound(0.5, 1.6), Bound(0.4, 2.5, log=True)),
               "stiffness and damping of the tracking response scaled on every joint", ()),
    EffectType("payload", False, ("mass", "com_x", "com_y", "com_z"),
               (Bound(0.0, 5.0), Bound(-0.15, 0.15), Bound(-0.1, 0.1), Bound(-0.1, 0.1)),
               "stance torques higher than the model's, biased towards the loaded side", ("stance",),
               floating_only=True),
    EffectType("foot_friction", False, ("mu",), (Bound(0.1, 1.5, log=True),),
               "feet that slide under tangential load", ("stance",), floating_only=True),
]}


def nominal_params(mj_model, robot, joint_dofs: np.ndarray) -> ModelParams:
    """The nominal model's parameters: the MJCF's joint properties, the robot's torque limits."""
    J = len(robot.joint_names)
    limit = np.array(robot.per_joint(robot.torque_limit, "torque_limit"))
    return ModelParams(
        frictionloss=mj_model.dof_frictionloss[joint_dofs].astype(float).copy(),
        damping=mj_model.dof_damping[joint_dofs].astype(float).copy(),
        armature=mj_model.dof_armature[joint_dofs].astype(float).copy(),
        backlash=np.zeros(J), encoder_offset=np.zeros(J), motor_strength=np.ones(J),
        stall_torque=limit.copy(), no_load_speed=np.full(J, np.inf), delay_steps=np.zeros(J, dtype=int),
    )


_ATTR = {"coulomb_friction": "frictionloss", "viscous_damping": "damping", "armature": "armature",
         "backlash": "backlash", "encoder_offset": "encoder_offset", "motor_strength": "motor_strength"}


def apply(mp: ModelParams, typ: str, joint_idx: list[int], values: np.ndarray) -> ModelParams:
    """A copy of ``mp`` with effect ``typ`` at ``values`` (flat vector, see ``EffectType.params``)."""
    out = mp.copy()
    values = np.asarray(values, float).ravel()
    if typ in _ATTR:
        getattr(out, _ATTR[typ])[joint_idx] = values[: len(joint_idx)]
    elif typ == "torque_speed_limit":
        v = values.reshape(len(joint_idx), 2)
        out.stall_torque[joint_idx] = v[:, 0]
        out.no_load_speed[joint_idx] = v[:, 1]
    elif typ == "actuator_latency":
        out.delay_steps[joint_idx] = int(round(values[0] / DT))
    elif typ == "pd_gain_scale":
        out.kp_scale, out.kd_scale = float(values[0]), float(values[1])
    elif typ == "payload":
        out.payload_mass = float(values[0])
        out.payload_com = values[1:4].copy()
    elif typ == "foot_friction":
        out.foot_mu = float(values[0])
    else:
        raise KeyError(f"unknown effect type {typ!r}")
    return out


def to_contract(typ: str, joints: list[str], values: np.ndarray, all_joints: bool = False) -> dict:
    """The contract's json form of a fitted effect."""
    values = np.asarray(values, float).ravel()
    if typ in _ATTR:
        return {"type": typ, "joints": list(joints), "params": {j: float(v) for j, v in zip(joints, values)}}
    if typ == "torque_speed_limit":
        v = values.reshape(len(joints), 2)
        return {"type": typ, "joints": list(joints),
                "params": {j: {"stall_torque": float(a), "no_load_speed": float(b)} for j, (a, b) in zip(joints, v)}}
    if typ == "actuator_latency":
        return {"type": typ, "joints": [] if all_joints else list(joints),
                "params": {"latency": round(float(values[0]) / DT) * DT}}
    if typ == "pd_gain_scale":
        return {"type": typ, "joints": [], "params": {"kp": float(values[0]), "kd": float(values[1])}}
    if typ == "payload":
        return {"type": typ, "joints": [], "params": {"mass": float(values[0]), "com": [float(c) for c in values[1:4]]}}
    if typ == "foot_friction":
        return {"type": typ, "joints": [], "params": {"mu": float(values[0])}}
    raise KeyError(typ)


def from_contract(effect: dict, joint_names: list[str]) -> tuple[list[int], np.ndarray]:
    """(joint indices, flat values) of a contract effect (inverse of ``to_contract``)."""
    typ, p = effect["type"], effect["params"]
    joints = effect["joints"] or (list(joint_names) if typ == "actuator_latency" else [])
    idx = [joint_names.index(j) for j in joints]
    if typ in _ATTR:
        return idx, np.array([p[j] for j in joints], float)
    if typ == "torque_speed_limit":
        return idx, np.array([[p[j]["stall_torque"], p[j]["no_load_speed"]] for j in joints], float).ravel()
    if typ == "actuator_latency":
        return idx, np.array([p["latency"]])
    if typ == "pd_gain_scale":
        return idx, np.array([p["kp"], p["kd"]])
    if typ == "payload":
        return idx, np.array([p["mass"], *p["com"]])
    if typ == "foot_friction":
        return idx, np.array([p["mu"]])
    raise KeyError(typ)


def apply_contract(mp: ModelParams, effects: list[dict], joint_names: list[str]) -> ModelParams:
    for e in effects:
        idx, vals = from_contract(e, joint_names)
        mp = apply(mp, e["type"], idx, vals)
    return mp


def unit_bounds(typ: str, n_joints: int) -> list[Bound]:
    et = EFFECTS[typ]
    return list(et.bounds) * (n_joints if et.per_joint else 1)
