"""Torque limits of an electric motor: a constant limit and the torque-speed line."""

from __future__ import annotations

import torch


def torque_speed_limit(qd: torch.Tensor, stall_torque: torch.Tensor, no_load_speed: torch.Tensor) -> torch.Tensor:
    """Largest torque magnitude the motor can give at joint speed ``qd``, N·m.

    ``stall_torque * (1 - |qd| / no_load_speed)``, never below zero. An infinite
    ``no_load_speed`` turns the line into the constant ``stall_torque``.
    Shapes broadcast to (num_worlds, num_joints).
    """
    return (stall_torque * (1.0 - qd.abs() / no_load_speed)).clamp_min(0.0)


def clip_torque(tau: torch.Tensor, limit: torch.Tensor) -> torch.Tensor:
    """Clip ``tau`` to ``[-limit, limit]`` elementwise, N·m."""
    return torch.maximum(torch.minimum(tau, limit), -limit)
