"""Termination terms: each returns (num_envs,) bool."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import torch

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv


def time_out(env: LeggedEnv) -> torch.Tensor:
    return env.episode_length_buf >= env.max_episode_length


def illegal_contact(env: LeggedEnv) -> torch.Tensor:
    """A body outside the robot's allowed contact bodies touches the ground."""
    return (env.body_contact & env.illegal_contact_body_mask).any(-1)


def bad_orientation(env: LeggedEnv, limit_angle: float = 1.0) -> torch.Tensor:
    """The base tilts more than ``limit_angle`` rad from upright."""
    return env.projected_gravity_b[:, 2] > -math.cos(limit_angle)


def base_height_below(env: LeggedEnv, min_height: float = 0.1) -> torch.Tensor:
    """Base lower than ``min_height`` m."""
    return env.base_pos_w[:, 2] < min_height
