"""Torque limits of an electric motor: a constant limit and the torque-speed line.

Both functions take torch tensors or numpy arrays (all arguments of one kind), so training and
the plain-MuJoCo loops (sim2sim, the jump rollout check) run the same law. A tensor takes its own
methods (``clamp_min``, ``minimum``, ``maximum``), so this module does not import torch.
"""

from __future__ import annotations

import numpy as np

from legged_lab.actuators.pd import Array


def torque_speed_limit(qd: Array, stall_torque: Array, no_load_speed: Array) -> Array:
    """Largest torque magnitude the motor can give at joint speed ``qd``, N·m.

    ``stall_torque * (1 - |qd| / no_load_speed)``, never below zero. An infinite
    ``no_load_speed`` turns the line into the constant ``stall_torque``.
    Shapes broadcast to (num_worlds, num_joints).
    """
    line = stall_torque * (1.0 - abs(qd) / no_load_speed)
    return line.clamp_min(0.0) if hasattr(line, "clamp_min") else np.maximum(line, 0.0)


def clip_torque(tau: Array, limit: Array) -> Array:
    """Clip ``tau`` to ``[-limit, limit]`` elementwise, N·m (``limit`` >= 0)."""
    if hasattr(tau, "clamp_min"):  # a torch tensor
        return tau.minimum(limit).maximum(-limit)
    return np.maximum(np.minimum(tau, limit), -limit)
