"""How the actuator-level effects reach ``legged_lab.actuators.JointActuator``.

``backlash``, ``encoder_offset``, ``motor_strength`` and ``torque_speed_limit`` set the per-joint
``JointActuator.params`` named by their parameters' ``field``; ``pd_gain_scale`` sets ``kp_scale``
and ``kd_scale``; ``actuator_latency`` becomes the per-joint command delay in whole physics steps. A discovered effect (outside the
table, ``effects.correction``) becomes the actuator's per-joint torque correction.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch

from legged_lab.effects.catalogue import EFFECT_TYPES
from legged_lab.effects.correction import N_TERMS, correction_arrays
from legged_lab.effects.params import ModelParams

PER_JOINT_FIELDS = tuple(p.field for e in EFFECT_TYPES.values() if e.place == "actuator" and e.per_joint
                         for p in e.params)
"""``JointActuator.params`` keys that per-joint effects set: backlash, encoder_offset, motor_strength,
stall_torque, no_load_speed."""


def actuator_effects(effects: list[dict], joint_names: list[str], dt: float = 0.002) -> dict[str, Any]:
    """Per-joint values for ``JointActuator`` from the actuator-level effects of a validated list.

    Returns a dict with any of ``backlash``, ``encoder_offset``, ``motor_strength``, ``stall_torque``,
    ``no_load_speed`` (lists over ``joint_names``, NaN where the effect leaves the joint nominal),
    ``kp_scale``, ``kd_scale`` (floats), ``delay_steps`` (list of ints, physics steps of ``dt`` s) and
    ``torque_correction`` ((J, N_TERMS) coefficients, (J,) q_ref rad) of the discovered effects.
    """
    J = len(joint_names)
    idx = {n: i for i, n in enumerate(joint_names)}
    out: dict[str, Any] = {}
    correction = correction_arrays(effects, joint_names)
    if correction is not None:
        out["torque_correction"] = correction
    for e in effects:
        if e["type"] not in EFFECT_TYPES:  # a discovered torque correction, collected above
            continue
        et, p = EFFECT_TYPES[e["type"]], e["params"]
        if et.place != "actuator":
            continue
        if et.per_joint:
            for q in et.params:
                a = out.setdefault(q.field, [math.nan] * J)
                for j in e["joints"]:
                    a[idx[j]] = float(p[j] if len(et.params) == 1 else p[j][q.name])
        elif et.joints == "optional":  # actuator_latency
            steps = int(round(float(p["latency"]) / dt))
            d = out.setdefault("delay_steps", [0] * J)
            for j in e["joints"] or joint_names:
                d[idx[j]] = steps
        else:  # pd_gain_scale
            for q in et.params:
                out[q.field] = float(p[q.name])
    return out


def apply_actuator_effects(actuator, effects: list[dict], joint_names: list[str], dt: float = 0.002) -> None:
    """Set a ``JointActuator``'s per-joint parameters from the actuator-level effects (all worlds)."""
    vals = actuator_effects(effects, joint_names, dt)
    # the gear-play lag integrates over the simulation's physics step
    actuator.params["backlash_dt"].fill_(dt)
    for key in PER_JOINT_FIELDS:
        if key in vals:
            v = torch.tensor(vals[key], dtype=torch.float32, device=actuator.device)
            keep = torch.isnan(v)
            actuator.params[key].copy_(torch.where(keep, actuator.params[key], v.expand_as(actuator.params[key])))
    for key in ("kp_scale", "kd_scale"):
        if key in vals:
            actuator.params[key].fill_(vals[key])
    if "delay_steps" in vals:
        actuator.set_joint_delay(torch.tensor(vals["delay_steps"], device=actuator.device))
    if "torque_correction" in vals:
        coef, q_ref = vals["torque_correction"]
        actuator.set_torque_correction(torch.as_tensor(coef, dtype=torch.float32, device=actuator.device),
                                       torch.as_tensor(q_ref, dtype=torch.float32, device=actuator.device))


def write_actuator_params(actuator, params: list[ModelParams]) -> None:
    """World w of ``actuator`` gets the actuator-level values of ``params[w]``."""
    dev = actuator.device
    f = lambda xs: torch.as_tensor(np.stack(xs), dtype=torch.float32, device=dev)
    a, J = actuator.params, actuator.num_joints
    for key in PER_JOINT_FIELDS:
        a[key].copy_(f([getattr(p, key) for p in params]))
    a["kp_scale"].copy_(f([np.full(J, p.kp_scale) for p in params]))
    a["kd_scale"].copy_(f([np.full(J, p.kd_scale) for p in params]))
    actuator.set_joint_delay(torch.as_tensor(np.stack([p.delay_steps for p in params]), device=dev))
    if any(p.correction is not None for p in params):
        zero = np.zeros((J, N_TERMS))
        coef = f([zero if p.correction is None else p.correction for p in params])
        q_ref = f([np.zeros(J) if p.correction_ref is None else p.correction_ref for p in params])
        actuator.set_torque_correction(coef, q_ref)
    else:
        actuator.set_torque_correction(None, None)
