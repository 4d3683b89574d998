"""Velocity commands (vx, vy, yaw rate) in the base frame, resampled on a per-world timer."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from legged_lab.envs.cfg import VelocityCommandCfg

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv


class VelocityCommand:
    def __init__(self, env: LeggedEnv, cfg: VelocityCommandCfg):
        self.env, self.cfg = env, cfg
        n = env.num_envs
        self.command = torch.zeros(n, 3, device=env.device)
        """(num_envs, 3): vx m/s, vy m/s, yaw rate rad/s."""
        self.time_left = torch.zeros(n, device=env.device)
        lo = torch.tensor([cfg.lin_vel_x[0], cfg.lin_vel_y[0], cfg.ang_vel_z[0]], device=env.device)
        hi = torch.tensor([cfg.lin_vel_x[1], cfg.lin_vel_y[1], cfg.ang_vel_z[1]], device=env.device)
        self.low, self.span = lo, hi - lo

    def resample(self, mask: torch.Tensor) -> None:
        n = self.env.num_envs
        new = self.low + self.span * torch.rand(n, 3, device=self.env.device)
        standing = torch.rand(n, 1, device=self.env.device) < self.cfg.standing_fraction
        new = torch.where(standing, torch.zeros_like(new), new)
        self.command.copy_(torch.where(mask.unsqueeze(-1), new, self.command))
        lo, hi = self.cfg.resampling_time_s
        period = lo + (hi - lo) * torch.rand(n, device=self.env.device)
        self.time_left.copy_(torch.where(mask, period, self.time_left))

    def step(self, dt: float) -> None:
        self.time_left -= dt
        self.resample(self.time_left <= 0)

    def ranges(self) -> dict:
        c = self.cfg
        return {"name": "velocity_command", "dim": 3,
                "range": [list(c.lin_vel_x), list(c.lin_vel_y), list(c.ang_vel_z)], "units": ["m/s", "m/s", "rad/s"]}
