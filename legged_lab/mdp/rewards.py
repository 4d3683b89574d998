"""Reward terms: each returns (num_envs,); the manager multiplies by weight and control dt."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv


def track_lin_vel_xy_exp(env: LeggedEnv, std: float = 0.5) -> torch.Tensor:
    """exp(-||v_cmd_xy - v_xy||^2 / std^2); std in m/s."""
    err = (env.command.command[:, :2] - env.base_lin_vel_b[:, :2]).square().sum(-1)
    return torch.exp(-err / std**2)


def track_ang_vel_z_exp(env: LeggedEnv, std: float = 0.5) -> torch.Tensor:
    """exp(-(w_cmd - w_z)^2 / std^2); std in rad/s."""
    err = (env.command.command[:, 2] - env.base_ang_vel_b[:, 2]).square()
    return torch.exp(-err / std**2)


def lin_vel_z_l2(env: LeggedEnv) -> torch.Tensor:
    return env.base_lin_vel_b[:, 2].square()


def ang_vel_xy_l2(env: LeggedEnv) -> torch.Tensor:
    return env.base_ang_vel_b[:, :2].square().sum(-1)


def flat_orientation_l2(env: LeggedEnv) -> torch.Tensor:
    return env.projected_gravity_b[:, :2].square().sum(-1)


def base_height_l2(env: LeggedEnv, target_height: float = 0.3) -> torch.Tensor:
    """Squared deviation of the base height from ``target_height`` (m) on flat ground."""
    return (env.base_pos_w[:, 2] - target_height).square()


def joint_torques_l2(env: LeggedEnv) -> torch.Tensor:
    return env.joint_torque.square().sum(-1)


def joint_acc_l2(env: LeggedEnv) -> torch.Tensor:
    return ((env.joint_vel - env.last_joint_vel) / env.dt).square().sum(-1)


def action_rate_l2(env: LeggedEnv) -> torch.Tensor:
    return (env.actions - env.last_actions).square().sum(-1)


def joint_pos_limits(env: LeggedEnv, soft_ratio: float = 0.95) -> torch.Tensor:
    """How far joints go past ``soft_ratio`` of their range, rad (num_envs,); an unlimited joint adds 0."""
    lo, hi = env.joint_pos_limits[:, 0], env.joint_pos_limits[:, 1]
    limited = torch.isfinite(lo) & torch.isfinite(hi)
    lo, hi = torch.where(limited, lo, 0.0), torch.where(limited, hi, 0.0)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * soft_ratio
    q = env.joint_pos
    excess = (mid - half - q).clamp_min(0.0) + (q - mid - half).clamp_min(0.0)
    return torch.where(limited, excess, 0.0).sum(-1)


def feet_air_time(env: LeggedEnv, threshold_s: float = 0.5, command_threshold: float = 0.1) -> torch.Tensor:
    """Rewards steps longer than ``threshold_s`` at touchdown, only while a motion is commanded."""
    reward = ((env.last_feet_air_time - threshold_s) * env.feet_first_contact).sum(-1)
    moving = env.command.command[:, :2].norm(dim=-1) > command_threshold
    return reward * moving


def undesired_contacts(env: LeggedEnv) -> torch.Tensor:
    """Number of bodies other than the allowed ones touching the ground."""
    return (env.body_contact & env.illegal_contact_body_mask).float().sum(-1)


def stand_still(env: LeggedEnv, command_threshold: float = 0.1) -> torch.Tensor:
    """Joint deviation from the default pose while the command is zero, rad."""
    still = env.command.command.norm(dim=-1) < command_threshold
    return (env.joint_pos - env.default_joint_pos).abs().sum(-1) * still


def is_alive(env: LeggedEnv) -> torch.Tensor:
    return (~env.terminations.terminated).float()
