"""Gear backlash seen through a motor-side encoder, in the massless-rotor limit.

The motor angle ``q_motor`` (scaled to the joint) may sit anywhere in a dead band of full width
``b`` around the joint angle ``q``. A massless rotor crosses the band instantly, so at every
instant one of three things holds:

* the PD torque evaluated with the motor at ``q + b/2`` pushes forward: the gear is engaged on
  that side and transmits it;
* the torque evaluated at ``q - b/2`` pushes backward: engaged on the other side;
* otherwise the rotor floats in the band where the PD torque is zero, and nothing is
  transmitted.

This model has no hidden state, so it replays deterministically and vectorizes; its signature
is a dead zone of width ``b`` in the position error and a torque-sign-dependent offset of
``±b/2`` between the measured (motor-side) and the true joint angle.
"""

from __future__ import annotations

import torch


def backlash_pd(
    q_measured: torch.Tensor,
    qd: torch.Tensor,
    q_target: torch.Tensor,
    qd_target: torch.Tensor,
    tau_ff: torch.Tensor,
    kp: torch.Tensor,
    kd: torch.Tensor,
    width: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor]:
    """PD torque through a dead band; returns ``(tau, q_motor)``, each (num_worlds, num_joints).

    ``q_measured`` is the joint-side angle as the encoder would read it without backlash (rad),
    ``width`` the full band width (rad, >= 0). With ``width == 0`` this is the plain PD law.
    """
    half = 0.5 * width
    rest = kd * (qd_target - qd) + tau_ff
    tau_plus = kp * (q_target - (q_measured + half)) + rest
    tau_minus = kp * (q_target - (q_measured - half)) + rest
    forward = tau_plus > 0
    backward = tau_minus < 0
    tau = torch.where(forward, tau_plus, torch.where(backward, tau_minus, torch.zeros_like(tau_plus)))
    # In the band the rotor rests where the PD torque vanishes.
    floating = q_target + rest / kp.clamp_min(1e-9)
    q_motor = torch.where(forward, q_measured + half, torch.where(backward, q_measured - half, floating))
    return tau, q_motor
