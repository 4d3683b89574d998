"""Gear backlash with a motor-side state: the rotor lags through the dead band.

A geared joint drive has play between the motor (rotor + input gear) and the link. We model it
with one state per joint, the slack ``s = q_motor - q_joint`` (rad, scaled to the joint side),
confined to the band ``[-b/2, +b/2]`` of full width ``b``:

* the driver's encoder sits on the motor (as on the Go1, before the gearbox), so the driver's PD
  law and the logged joint state see the motor side: ``q_meas = q + s + encoder_offset``,
  ``qd_meas = qd + sdot``;
* engaged: ``s`` rests on the upper stop with a non-negative driver torque, or on the lower stop
  with a non-positive one. The gear transmits the torque and the motor moves with the link;
* free: otherwise. The gear transmits nothing, and the rotor, whose inertia is lumped into the
  joint's armature (small next to the PD's damping, so the rotor itself has no time to
  accelerate), moves so that the driver's torque on it stays zero:
  ``kp (q_target - q - s - offset) + kd (qd_target - qd - sdot) + tau_ff = 0``. With ``tau0``
  the driver torque at ``sdot = 0`` this is ``sdot = tau0 / kd``: a first-order lag of time
  constant ``kd / kp`` towards the rest point ``s + tau0 / kp``, which ends on a stop.

Per physics step the linear lag is integrated exactly with the targets, the link state and
``tau0`` held over the step (``s += tau0 * dt / kd * (1 - exp(-x)) / x``, ``x = kp dt / kd``),
then clamped to the band. ``kd = 0`` is the limit of an undamped massless rotor: it reaches its
rest point in one step. ``b = 0`` is the plain PD law (always engaged).

Everything is elementwise on preallocated tensors with ``torch.where`` (no branching on tensor
values), so the step is capturable in a CUDA graph; the slack is updated in place.
"""

from __future__ import annotations

import torch

from legged_lab.actuators.pd import pd_torque


def backlash_pd(
    q_measured: torch.Tensor,
    qd: torch.Tensor,
    q_target: torch.Tensor,
    qd_target: torch.Tensor,
    tau_ff: torch.Tensor,
    kp: torch.Tensor,
    kd: torch.Tensor,
    width: torch.Tensor,
    slack: torch.Tensor,
    dt: torch.Tensor | float,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """One physics step of the PD driver through the gear play.

    Shapes (num_worlds, num_joints). ``q_measured``: joint-side angle plus encoder offset (rad),
    i.e. what the encoder would read without play; ``qd`` joint velocity (rad/s); targets and
    ``tau_ff`` as the driver holds them; ``kp`` N·m/rad, ``kd`` N·m·s/rad effective gains;
    ``width`` full band (rad, >= 0); ``slack`` (rad) the state at the step's start, advanced in
    place to the step's end; ``dt`` the physics step (s).

    Returns ``(tau, q_motor, qd_motor)``: the torque the gear transmits this step (N·m, before
    motor limits), and the motor-side encoder reading ``q_measured + s`` (rad) and ``qd + sdot``
    (rad/s) at the step's start.
    """
    half = 0.5 * width
    s = torch.maximum(torch.minimum(slack, half), -half)  # a band narrowed since the last step
    q_motor = q_measured + s
    tau0 = pd_torque(q_target, q_motor, qd, kp, kd, qd_target, tau_ff)
    engaged = ((s >= half) & (tau0 >= 0)) | ((s <= -half) & (tau0 <= 0))
    kd_safe = kd.clamp_min(1e-6)
    sdot = torch.where(engaged, torch.zeros_like(tau0), tau0 / kd_safe)
    # exact step of the lag ds/dt = (tau0 - kp (s' - s)) / kd; phi = (1 - e^-x) / x -> 1 as x -> 0
    x = (kp * dt / kd_safe).clamp_min(1e-12)
    phi = -torch.expm1(-x) / x
    s_free = s + sdot * dt * phi
    slack.copy_(torch.where(engaged, s, torch.maximum(torch.minimum(s_free, half), -half)))
    tau = torch.where(engaged, tau0, torch.zeros_like(tau0))
    return tau, q_motor, qd + sdot
