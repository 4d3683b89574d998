"""Observation terms: each returns (num_envs, dim). Names match policy.md's table."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import torch

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv


def base_lin_vel(env: LeggedEnv) -> torch.Tensor:
    """(num_envs, 3) base linear velocity in the base frame, m/s."""
    return env.base_lin_vel_b


def base_ang_vel(env: LeggedEnv) -> torch.Tensor:
    """(num_envs, 3) base angular velocity in the base frame, rad/s."""
    return env.base_ang_vel_b


def projected_gravity(env: LeggedEnv) -> torch.Tensor:
    """(num_envs, 3) unit gravity vector in the base frame."""
    return env.projected_gravity_b


def base_height(env: LeggedEnv) -> torch.Tensor:
    """(num_envs, 1) base height above the (flat) ground, m."""
    return env.base_pos_w[:, 2:3]


def velocity_command(env: LeggedEnv) -> torch.Tensor:
    """(num_envs, 3) commanded vx, vy (m/s) and yaw rate (rad/s)."""
    return env.command.command


def joint_pos_rel(env: LeggedEnv) -> torch.Tensor:
    """(num_envs, num_joints) q - default_joint_pos, rad."""
    return env.joint_pos - env.default_joint_pos


def joint_pos(env: LeggedEnv) -> torch.Tensor:
    return env.joint_pos


def joint_vel(env: LeggedEnv) -> torch.Tensor:
    """(num_envs, num_joints) rad/s."""
    return env.joint_vel


def last_action(env: LeggedEnv) -> torch.Tensor:
    """(num_envs, num_joints) the previous policy output, unscaled."""
    return env.actions


def gait_phase(env: LeggedEnv, period_s: float = 0.5) -> torch.Tensor:
    """(num_envs, 2) (cos, sin) of 2*pi*t/period_s, t the time since the episode start."""
    t = env.episode_length_buf.float() * env.dt
    angle = 2.0 * math.pi * t / period_s
    return torch.stack([torch.cos(angle), torch.sin(angle)], dim=-1)


def feet_contact(env: LeggedEnv) -> torch.Tensor:
    """(num_envs, num_feet) 1 where the foot touches the ground (privileged)."""
    return env.feet_contact.float()
