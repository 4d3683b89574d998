"""A model's physical parameters as absolute values (``ModelParams``), and the conversions between
a contract effect, its flat value vector and ``ModelParams``.

The flat vector of an effect lists ``EffectType.flat_names`` per joint, joint-major, for a per-joint
effect (``torque_speed_limit`` on joints a, b: ``[stall_a, no_load_a, stall_b, no_load_b]``) or once
for the whole effect (``payload``: ``[mass, com_x, com_y, com_z]``). It is what the calibrator's
fitter searches over.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from legged_lab.effects.catalogue import EFFECT_TYPES
from legged_lab.effects.correction import N_TERMS, REFERENCE_KEY, TERM_KEYS


@dataclass
class ModelParams:
    """Absolute physical parameters of one model (SI units), per joint (J,) or global; the fields
    are the ``Param.field`` names of the catalogue."""

    frictionloss: np.ndarray    # N·m
    damping: np.ndarray         # N·m·s/rad
    armature: np.ndarray        # kg·m²
    backlash: np.ndarray        # rad, full band
    encoder_offset: np.ndarray  # rad
    motor_strength: np.ndarray  # ratio
    stall_torque: np.ndarray    # N·m
    no_load_speed: np.ndarray   # rad/s (inf: no torque-speed line)
    delay_steps: np.ndarray     # int, physics steps, per joint
    kp_scale: float = 1.0
    kd_scale: float = 1.0
    payload_mass: float = 0.0   # kg
    payload_com: np.ndarray = field(default_factory=lambda: np.zeros(3))  # m, base frame
    foot_mu: float | None = None  # None: the model's own
    correction: np.ndarray | None = None      # (J, N_TERMS) discovered torque correction (effects.correction)
    correction_ref: np.ndarray | None = None  # (J,) rad, q_ref of its position term

    def copy(self) -> ModelParams:
        return copy.deepcopy(self)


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


def apply(mp: ModelParams, typ: str, joint_idx: list[int], values, dt: float) -> ModelParams:
    """A copy of ``mp`` with effect ``typ`` at ``values`` (its flat vector) on the joints
    ``joint_idx``; a time parameter becomes whole physics steps of ``dt`` (s)."""
    if typ not in EFFECT_TYPES:
        raise KeyError(f"unknown effect type {typ!r}")
    et = EFFECT_TYPES[typ]
    out = mp.copy()
    values = np.asarray(values, float).ravel()
    if et.per_joint:
        k = len(et.params)
        v = values[: len(joint_idx) * k].reshape(len(joint_idx), k)
        for i, p in enumerate(et.params):
            getattr(out, p.field)[joint_idx] = v[:, i]
        return out
    at = 0
    for p in et.params:
        if p.whole_steps:
            getattr(out, p.field)[joint_idx] = int(round(values[at] / dt))
        elif p.size == 1:
            setattr(out, p.field, float(values[at]))
        else:
            setattr(out, p.field, values[at : at + p.size].copy())
        at += p.size
    return out


def to_contract(typ: str, joints: list[str], values, dt: float, all_joints: bool = False) -> dict:
    """The contract's json form of effect ``typ`` at ``values`` (flat vector) on ``joints``; a time
    parameter is rounded to whole physics steps of ``dt``, and ``all_joints`` writes ``joints: []``."""
    if typ not in EFFECT_TYPES:
        raise KeyError(typ)
    et = EFFECT_TYPES[typ]
    values = np.asarray(values, float).ravel()
    if et.per_joint:
        v = values.reshape(len(joints), len(et.params))
        if len(et.params) == 1:
            params = {j: float(x) for j, x in zip(joints, v[:, 0])}
        else:
            params = {j: {p.name: float(x) for p, x in zip(et.params, row)} for j, row in zip(joints, v)}
        return {"type": typ, "joints": list(joints), "params": params}
    params, at = {}, 0
    for p in et.params:
        if p.whole_steps:
            params[p.name] = round(float(values[at]) / dt) * dt
        elif p.size == 1:
            params[p.name] = float(values[at])
        else:
            params[p.name] = [float(c) for c in values[at : at + p.size]]
        at += p.size
    keep_joints = et.joints == "optional" and not all_joints
    return {"type": typ, "joints": list(joints) if keep_joints else [], "params": params}


def from_contract(effect: dict, joint_names: list[str]) -> tuple[list[int], np.ndarray]:
    """(joint indices, flat values) of a contract effect (inverse of ``to_contract``); an
    "optional"-joints effect with ``joints: []`` acts on every joint."""
    typ, p = effect["type"], effect["params"]
    if typ not in EFFECT_TYPES:
        raise KeyError(typ)
    et = EFFECT_TYPES[typ]
    joints = effect["joints"] or (list(joint_names) if et.joints == "optional" else [])
    idx = [joint_names.index(j) for j in joints]
    if et.per_joint:
        if len(et.params) == 1:
            return idx, np.array([p[j] for j in joints], float)
        return idx, np.array([[p[j][q.name] for q in et.params] for j in joints], float).ravel()
    flat: list[float] = []
    for q in et.params:
        flat += [p[q.name]] if q.size == 1 else list(p[q.name])
    return idx, np.array(flat, float)


def apply_correction(mp: ModelParams, joint_idx: list[int], coef: np.ndarray, q_ref: np.ndarray) -> ModelParams:
    """A copy of ``mp`` with a discovered torque correction added on ``joint_idx``: ``coef``
    (len(joint_idx), N_TERMS) coefficients in ``correction.TERMS`` order, ``q_ref`` (len(joint_idx),) rad."""
    out = mp.copy()
    J = len(out.frictionloss)
    if out.correction is None:
        out.correction, out.correction_ref = np.zeros((J, N_TERMS)), np.zeros(J)
    out.correction[joint_idx] += np.asarray(coef, float).reshape(len(joint_idx), N_TERMS)
    out.correction_ref[joint_idx] = np.asarray(q_ref, float)
    return out


def apply_contract(mp: ModelParams, effects: list[dict], joint_names: list[str], dt: float) -> ModelParams:
    """``mp`` with every contract effect of ``effects`` applied in order (a discovered type as its
    torque correction)."""
    for e in effects:
        if e["type"] not in EFFECT_TYPES:
            joints = list(e["params"])
            coef = np.array([[e["params"][j].get(k, 0.0) for k in TERM_KEYS] for j in joints], float)
            q_ref = np.array([e["params"][j].get(REFERENCE_KEY, 0.0) for j in joints], float)
            mp = apply_correction(mp, [joint_names.index(j) for j in joints], coef, q_ref)
            continue
        idx, vals = from_contract(e, joint_names)
        mp = apply(mp, e["type"], idx, vals, dt)
    return mp
