"""Jump-task terms: tracking rewards against the verified jump, observations of the command and
the jump clock, the start-state event, and the terminations with the landing verdict. Each reads
the per-world jump state ``env.command`` (a ``tasks.jumping.reference.JumpReference``); shapes are
(num_envs,) unless stated.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import torch

from legged_lab.utils.math import wrap_to_pi, yaw_from_quat

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv


# --- rewards: MIMOC-style squared exponentials --------------------------------------------------------
def _reference(env: LeggedEnv, quantity: str) -> tuple[torch.Tensor, torch.Tensor]:
    """(reference, robot value) of a tracked quantity; states compare with frame k + 1, torques with frame k."""
    ref = env.command
    b, v = env.base_qpos_adr, env.base_qvel_adr
    if quantity == "joint_torque":
        return ref.torque_ref[ref.rows(0)], env.joint_torque
    rows = ref.rows(1)
    if quantity == "joint_pos":
        return ref.qpos_ref[rows][:, env.joint_qpos_idx], env.joint_pos
    if quantity == "joint_vel":
        return ref.qvel_ref[rows][:, env.joint_qvel_idx], env.joint_vel
    if quantity == "base_pos":
        return ref.qpos_ref[rows, b : b + 3], env.base_pos_w
    if quantity == "base_lin_vel":
        return ref.qvel_ref[rows, v : v + 3], env.base_lin_vel_w  # world frame, as MuJoCo's free joint keeps it
    if quantity == "base_ang_vel":
        return ref.qvel_ref[rows, v + 3 : v + 6], env.base_ang_vel_b  # body frame
    if quantity == "feet_pos":
        return ref.feet_ref[rows], env.feet_pos_w
    raise ValueError(f"jump reward: unknown tracked quantity {quantity!r}")


def tracking_exp(env: LeggedEnv, quantity: str, std: float) -> torch.Tensor:
    """exp(-mean_i ||ref_i - x_i||^2 / std^2) over the quantity's elements i (joints, feet or the one
    base vector); ``std`` in the quantity's SI unit (rad, rad/s, N·m, m, m/s)."""
    ref, x = _reference(env, quantity)
    err = (ref - x).square()
    err = err.sum(-1).mean(-1) if err.dim() == 3 else (err.mean(-1) if quantity.startswith("joint") else err.sum(-1))
    return torch.exp(-err / std**2)


def orientation_exp(env: LeggedEnv, std: float) -> torch.Tensor:
    """exp(-angle^2 / std^2), angle (rad) between the base and the reference orientation (frame k + 1)."""
    b = env.base_qpos_adr
    q_ref = env.command.qpos_ref[env.command.rows(1), b + 3 : b + 7]
    dot = (q_ref * env.base_quat_w).sum(-1).abs().clamp(max=1.0)
    angle = 2.0 * torch.acos(dot)
    return torch.exp(-angle.square() / std**2)


# --- observations ---------------------------------------------------------------------------------------
def jump_command(env: LeggedEnv) -> torch.Tensor:
    """(num_envs, 5): distance to the obstacle (m), yaw to it (rad), obstacle height (m), jump (m), final yaw (rad)."""
    return env.command.command


def jump_clock(env: LeggedEnv) -> torch.Tensor:
    """(num_envs, 5): progress through the plan (0 at take-off preparation, 1 at its end, then
    growing through the hold) and the plan's contact flags of the four feet at this frame (a
    deterministic function of the command and the time, like a gait clock)."""
    ref = env.command
    return torch.cat([ref.progress().unsqueeze(-1), ref.contact_ref[ref.rows(0)]], dim=-1)


# --- events --------------------------------------------------------------------------------------------------
def reset_to_jump_start(env: LeggedEnv, mask: torch.Tensor) -> None:
    """The masked worlds start in frame 0 of the jump ``resample`` drew (standing, before the push)."""
    rows = env.command.rows(0)
    m = mask.unsqueeze(-1)
    env.reset_qpos.copy_(torch.where(m, env.command.qpos_ref[rows], env.reset_qpos))
    env.reset_qvel.copy_(torch.where(m, env.command.qvel_ref[rows], env.reset_qvel))


# --- terminations and the landing verdict ------------------------------------------------------------------
def obstacle_contact(env: LeggedEnv) -> torch.Tensor:
    """Any robot body touches the obstacle box."""
    g = env.command.obstacle_geom
    if g < 0:
        return torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
    return env.sim.body_ground_contact(g, env.cfg.contact_threshold).any(-1)


def _unsafe(env: LeggedEnv, limit_angle: float) -> torch.Tensor:
    illegal = (env.body_contact & env.illegal_contact_body_mask).any(-1)
    tilted = env.projected_gravity_b[:, 2] > -math.cos(limit_angle)
    return illegal | tilted | obstacle_contact(env)


def off_reference(env: LeggedEnv, max_base_pos_error: float) -> torch.Tensor:
    """The base is more than ``max_base_pos_error`` (m) from the reference's base position.

    Without it, standing still is a local optimum: every frame pays some tracking reward, while a
    jump that clips the obstacle ends the episode at once, so a young policy learns to stay put on
    obstacle jumps (trained without this rule, 4096 worlds: 0 of 1602 obstacle jumps landed, all 2494
    flat ones).
    Ending an episode once the robot falls this far behind its plan removes that option.
    """
    ref, x = _reference(env, "base_pos")
    return (ref - x).norm(dim=-1) > max_base_pos_error


def landed(env: LeggedEnv, landing_tol: float, yaw_tol: float, min_height: float) -> torch.Tensor:
    """At rest in the landing zone: base xy within ``landing_tol`` (m, per axis) of where the verified
    jump's base came to rest, heading within ``yaw_tol`` (rad) of the final yaw, base above
    ``min_height`` (m)."""
    ref = env.command
    xy_err = (env.base_pos_w[:, :2] - ref.final_base_xy[ref.jump]).abs().amax(-1)
    yaw_err = wrap_to_pi(yaw_from_quat(env.base_quat_w) - ref.final_yaw[ref.jump]).abs()
    return (xy_err <= landing_tol) & (yaw_err <= yaw_tol) & (env.base_pos_w[:, 2] >= min_height)


def jump_end(env: LeggedEnv, landing_tol: float = 0.12, yaw_tol: float = 0.35, min_height: float = 0.15,
             limit_angle: float = 0.5, max_base_pos_error: float | None = None) -> torch.Tensor:
    """Time-out at the jump's last frame; records every ended episode's verdict in ``env.command``.

    An episode succeeds when it reaches its last frame safely (no illegal or obstacle contact, base
    tilt below ``limit_angle`` rad) and ``landed``; it fails when it ends earlier by an unsafe event
    (``unsafe_end``), by straying ``max_base_pos_error`` (m) from the plan (``off_reference``, when
    set: give both terms the same value), or ends at the last frame outside the landing zone.
    """
    end = env.command.at_end()
    unsafe = _unsafe(env, limit_angle)
    if max_base_pos_error is not None:
        unsafe = unsafe | off_reference(env, max_base_pos_error)
    ended = end | unsafe
    success = end & ~unsafe & landed(env, landing_tol, yaw_tol, min_height)
    env.command.record(ended, success)
    return end


def unsafe_end(env: LeggedEnv, limit_angle: float = 0.5) -> torch.Tensor:
    """A body other than the feet and lower legs touched the ground, a body touched the obstacle, or
    the base tilted more than ``limit_angle`` (rad)."""
    return _unsafe(env, limit_angle)
