"""The discovered torque correction: the one law that carries every effect type the calibrator
finds in the data outside the catalogue's table.

A discovered effect adds, on each of its joints, a joint torque (N·m) that is a sparse linear
combination of physically named terms of the joint's own state::

    tau_extra = sum_k c_k * f_k(q - q_ref, qd, tau_motor)

with ``q`` the joint angle (rad, link side), ``qd`` its velocity (rad/s), ``tau_motor`` the torque the
motor delivers (N·m) and ``q_ref`` (rad) the pose the position term is measured from. The terms and
the contract key (which names the coefficient's unit) of each are ``TERMS``; the velocity sign is
smoothed as ``tanh(qd / SIGN_SPEED)`` so that the law is continuous through a reversal. The torque
acts on the joint besides the motor's, so a joint torque sensor (the logged effort) does not see it.

In the contract a discovered effect is ``{"type": NAME, "joints": [...], "params": {joint: {KEY:
value, ...}}}``: ``NAME`` (outside the table) names the physics, each ``KEY`` is one of
``TERMS``' keys or ``REFERENCE_KEY``, and a key left out is a zero coefficient. Its keys alone say
which law it follows, so ``validate_effects`` and training load it without knowing its name.

``correction_features`` (numpy or torch) is used by both the calibrator's sparse fit and the joint
actuator (``legged_lab.actuators.JointActuator``), so the law is written once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

SIGN_SPEED = 0.05
"""rad/s: speed scale of the smoothed velocity sign ``tanh(qd / SIGN_SPEED)``."""


@dataclass(frozen=True)
class Term:
    key: str
    """Contract key: the coefficient's name and SI unit."""
    formula: str
    """The term in the law, in words a roboticist reads."""
    physics: str
    """The physics a correction dominated by this term is named after (its ``type``)."""


TERMS: tuple[Term, ...] = (
    Term("stiffness_Nm_per_rad", "(q - q_ref)", "joint_spring"),
    Term("damping_Nms_per_rad", "qd", "velocity_proportional_torque"),
    Term("dry_friction_Nm", "tanh(qd / 0.05 rad/s)", "dry_friction_torque"),
    Term("torque_gain_1", "tau_motor", "torque_proportional_loss"),
    Term("load_friction_1", "|tau_motor| * tanh(qd / 0.05 rad/s)", "load_dependent_friction"),
    Term("quadratic_drag_Nms2_per_rad2", "qd * |qd|", "quadratic_drag"),
    Term("bias_Nm", "1", "constant_torque_bias"),
)
TERM_KEYS = tuple(t.key for t in TERMS)
REFERENCE_KEY = "position_reference_rad"
N_TERMS = len(TERMS)


def correction_features(q_rel, qd, tau):
    """(..., N_TERMS) term values at joint displacement ``q_rel = q - q_ref`` (rad), velocity ``qd``
    (rad/s) and motor torque ``tau`` (N·m), all of one shape (...); numpy arrays or torch tensors."""
    if hasattr(qd, "clamp_min"):  # torch
        import torch

        sgn = torch.tanh(qd / SIGN_SPEED)
        return torch.stack([q_rel, qd, sgn, tau, tau.abs() * sgn, qd * qd.abs(), torch.ones_like(qd)], dim=-1)
    sgn = np.tanh(qd / SIGN_SPEED)
    return np.stack([q_rel, qd, sgn, tau, np.abs(tau) * sgn, qd * np.abs(qd), np.ones_like(qd)], axis=-1)


def is_torque_correction(effect: dict) -> bool:
    """True for a contract effect whose type is outside the table and whose per-joint ``params``
    are keyed by the correction's terms."""
    from legged_lab.effects.catalogue import EFFECT_TYPES

    p = effect.get("params")
    if effect.get("type") in EFFECT_TYPES or not isinstance(p, dict) or not p:
        return False
    keys = set(TERM_KEYS) | {REFERENCE_KEY}
    return all(isinstance(v, dict) and v and set(v) <= keys for v in p.values())


def correction_arrays(effects: list[dict], joint_names: list[str]) -> tuple[np.ndarray, np.ndarray] | None:
    """(coefficients (J, N_TERMS), q_ref (J,) rad) summed over the discovered effects of a
    validated list, or None when it has none. Two effects on one joint must share ``q_ref``
    where both have a position term (validated by ``validate_correction``)."""
    found = [e for e in effects if is_torque_correction(e)]
    if not found:
        return None
    idx = {n: i for i, n in enumerate(joint_names)}
    coef = np.zeros((len(joint_names), N_TERMS))
    q_ref = np.zeros(len(joint_names))
    for e in found:
        for j, p in e["params"].items():
            coef[idx[j]] += [float(p.get(k, 0.0)) for k in TERM_KEYS]
            if REFERENCE_KEY in p:
                q_ref[idx[j]] = float(p[REFERENCE_KEY])
    return coef, q_ref


def validate_correction(e: dict, joint_names: list[str], where: str, error) -> dict[str, Any]:
    """Normalized ``params`` of a discovered effect ``e`` (type outside the table); raises
    ``error`` (the catalogue's ``CalibrationError``) naming the field otherwise."""
    joints, params = e["joints"], e["params"]
    if not joints:
        raise error(f"{where}.joints: a discovered effect ({e['type']!r}) needs at least one joint")
    if set(params) != set(joints):
        raise error(f"{where}.params: keys {sorted(params)} must be the joints {sorted(joints)}")
    out: dict[str, Any] = {}
    for j in joints:
        p = params[j]
        for k, v in p.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
                raise error(f"{where}.params.{j}.{k}: expected a finite number, got {v!r}")
        out[j] = {k: float(v) for k, v in p.items()}
    return out


def correction_text(params: dict[str, float]) -> str:
    """The law of one joint's correction, ``tau_extra = c1 * term1 + ...`` with SI units."""
    parts = []
    for t in TERMS:
        if t.key in params and params[t.key] != 0.0:
            parts.append(f"{params[t.key]:.4g} ({t.key}) * {t.formula}")
    ref = params.get(REFERENCE_KEY)
    law = "tau_extra = " + (" + ".join(parts) if parts else "0")
    return law + (f", q_ref = {ref:.4g} rad" if ref is not None and "stiffness_Nm_per_rad" in params else "")


def physics_name(coef: np.ndarray, share: np.ndarray) -> str:
    """The ``type`` of a discovered correction: the physics of the term that explains the largest
    share (``share`` (N_TERMS,) of the residual variance each selected term removes)."""
    used = np.flatnonzero(coef != 0)
    if len(used) == 0:
        return "no_correction"
    return TERMS[int(used[np.argmax(share[used])])].physics
