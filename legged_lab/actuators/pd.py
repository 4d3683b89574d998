"""The joint PD law of the motor drivers."""

from __future__ import annotations

import torch


def pd_torque(
    q_target: torch.Tensor,
    q: torch.Tensor,
    qd: torch.Tensor,
    kp: torch.Tensor,
    kd: torch.Tensor,
    qd_target: torch.Tensor | float = 0.0,
    tau_ff: torch.Tensor | float = 0.0,
) -> torch.Tensor:
    """``tau = kp * (q_target - q) + kd * (qd_target - qd) + tau_ff``, N·m.

    All tensors broadcast to (num_worlds, num_joints); q in rad, qd in rad/s, kp in N·m/rad,
    kd in N·m·s/rad.
    """
    return kp * (q_target - q) + kd * (qd_target - qd) + tau_ff
