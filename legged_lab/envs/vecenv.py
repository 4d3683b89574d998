"""rsl-rl 5.5 ``VecEnv`` adapter around ``LeggedEnv``."""

from __future__ import annotations

import warnings

import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from legged_lab.envs.env import LeggedEnv


class RslRlVecEnv(VecEnv):
    def __init__(self, env: LeggedEnv):
        self.env = env
        self.num_envs = env.num_envs
        self.num_actions = env.num_actions
        self.max_episode_length = env.max_episode_length
        self.device = env.device
        self.cfg = env.cfg
        self._steps = 0

    @property
    def episode_length_buf(self) -> torch.Tensor:
        return self.env.episode_length_buf

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        self.env.episode_length_buf = value

    def _td(self, obs: dict[str, torch.Tensor]) -> TensorDict:
        return TensorDict(obs, batch_size=[self.num_envs], device=self.device)

    def get_observations(self) -> TensorDict:
        return self._td(self.env.get_observations())

    def step(self, actions: torch.Tensor):
        obs, reward, done, extras = self.env.step(actions)
        self._steps += 1
        if self._steps % self.max_episode_length == 0:
            # One host read per episode length: overflowed contact/constraint buffers silently
            # drop contacts, so say so, with what to raise.
            health = self.env.check_health()
            if health["overflow_worlds"]:
                warnings.warn(f"{health['overflow_worlds']} worlds overflowed their contact or constraint buffers "
                              f"(peak {health['max_contacts']} contacts of {health['contact_capacity']}); raise "
                              f"robot.nconmax / robot.njmax", RuntimeWarning, stacklevel=2)
        return self._td(obs), reward, done.long(), extras
