"""MIMOC terms: reference tracking rewards, the gait-clock observation, reference-state init and
the end-of-reference termination. Each reads the per-world reference state ``env.command``
(a ``tasks.mimoc.reference.ReferenceCommand``); shapes are (num_envs,) unless stated.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import torch

from legged_lab.utils.math import wrap_to_pi

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv


def _rpy(q: torch.Tensor) -> torch.Tensor:
    """(n, 3) ZYX roll, pitch, yaw (rad) of quaternions (n, 4) w x y z, as the dataset logs them."""
    w, x, y, z = q.unbind(-1)
    roll = torch.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = torch.asin((2 * (w * y - z * x)).clamp(-1.0, 1.0))
    yaw = torch.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return torch.stack([roll, pitch, yaw], dim=-1)


def _state(env: LeggedEnv, name: str) -> torch.Tensor:
    """The robot's value of tracked quantity ``name``, shaped like the reference's."""
    if name == "joint_pos":
        return env.joint_pos
    if name == "joint_vel":
        return env.joint_vel
    if name == "joint_torque":
        return env.joint_torque
    if name == "base_pos":
        return env.base_pos_w
    if name == "base_lin_vel_b":
        return env.base_lin_vel_b
    if name == "base_rpy":
        return _rpy(env.base_quat_w)
    if name == "base_ang_vel_b":
        return env.base_ang_vel_b
    if name == "foot_pos":
        return env.command.feet.pos_w()
    if name == "foot_vel":
        return env.command.feet.vel_w()
    raise ValueError(f"mimoc reward: unknown tracked quantity {name!r}")


def tracking_exp(env: LeggedEnv, quantity: str, sigma: float | None = None, per_element: bool = True,
                 which: str = "target") -> torch.Tensor:
    """MIMOC tracking: ``sum_i exp(-sigma * ||ref_i - x_i||^2)`` over the quantity's elements i.

    Elements are joints (joint_*), feet (foot_*: 3-vectors) or the one base vector (base_*, the
    sum has one element). ``sigma`` None takes the dataset width ``(2 / (max - min))^2`` that
    ``env.command.sigma`` computed. Orientation compares roll-pitch-yaw with the yaw difference
    wrapped to (-pi, pi]."""
    ref = env.command.ref(quantity, which)
    x = _state(env, quantity)
    diff = ref - x
    if quantity == "base_rpy":
        diff = wrap_to_pi(diff)
    s = env.command.sigma[quantity] if sigma is None else sigma
    if diff.dim() == 2 and quantity.startswith("joint"):
        err = diff.square()  # (n, joints): each joint is an element
    elif diff.dim() == 3:
        err = diff.square().sum(-1)  # (n, feet)
    else:
        err = diff.square().sum(-1, keepdim=True)  # (n, 1): one base element
    return torch.exp(-s * err).sum(-1)


def joint_torque_exp(env: LeggedEnv, sigma: float | None = None) -> torch.Tensor:
    """Torque tracking against the torque the reference applied over the step just taken (row
    ``start + k``; the env's ``joint_torque`` is the last physics substep's torque of that step)."""
    return tracking_exp(env, "joint_torque", sigma, which="frame")


# --- observation -----------------------------------------------------------------------------------------
def gait_clock(env: LeggedEnv, period_s: float = 0.0) -> torch.Tensor:
    """(num_envs, 2) (cos, sin) of 2*pi*phi, phi in [0, 1) the reference's gait clock.

    On deployment phi starts anywhere and advances by dt / period_s per step (``period_s`` is
    written into the policy metadata for that)."""
    angle = 2.0 * math.pi * env.command.phase
    return torch.stack([torch.cos(angle), torch.sin(angle)], dim=-1)


# --- events and terminations -------------------------------------------------------------------------------
def reset_to_reference(env: LeggedEnv, mask: torch.Tensor) -> None:
    """Reference-state init: the masked worlds start in the state of the frame ``resample`` drew
    (base xy at the world origin, everything else as in the reference)."""
    qpos, qvel = env.command.start_state()
    m = mask.unsqueeze(-1)
    env.reset_qpos.copy_(torch.where(m, qpos, env.reset_qpos))
    env.reset_qvel.copy_(torch.where(m, qvel, env.reset_qvel))


def reference_end(env: LeggedEnv) -> torch.Tensor:
    """The world reached the last usable frame of its reference segment."""
    return env.command.reference_end()


def episode_time_out(env: LeggedEnv) -> torch.Tensor:
    """The world ran the episode length (1 to 5 s) drawn at its reset."""
    return env.command.episode_over()
