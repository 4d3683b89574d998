"""An adversarial motion prior: a discriminator that learns to tell data motion from the policy's, and the
reward it pays (least-squares GAN, as in AMP, Peng et al. 2021).

The prior sees short snippets of per-step motion features: ``frames`` consecutive steps, (n, frames, D).
``MotionPrior`` holds

- the data snippets (normalized, on the device), cut by the task from its motion data;
- a replay buffer of the policy's snippets, written in the env step (in place, with a device-side
  pointer, so a captured step can record them);
- the discriminator and its Adam optimizer, trained once per PPO iteration by ``update`` (the runner
  calls every ``env.learners`` entry after the policy update), outside the step.

The reward term ``motion_prior_reward`` is a plain term: ``max(0, 1 - (d - 1)^2 / 4)`` of the
discriminator's output ``d`` on the world's current snippet, 1 where the snippet looks like data.
Targets are +1 for data and -1 for the policy, and a gradient penalty on the data snippets keeps the
discriminator smooth where the data is, so that its reward has a slope the policy can climb.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import torch
from torch import nn

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv


@dataclass
class MotionPriorCfg:
    enabled: bool = False
    """Whether the task that owns this config builds the prior (its reward term is ``motion_prior_reward``)."""
    frames: int = 2
    """Consecutive policy steps in one snippet (2: a transition s_t -> s_t+1, as in AMP)."""
    hidden: tuple[int, ...] = (512, 256)
    """Discriminator MLP hidden sizes (ReLU)."""
    learning_rate: float = 1.0e-4
    """Adam learning rate of the discriminator."""
    updates_per_iteration: int = 8
    """Minibatch steps of the discriminator after each PPO iteration."""
    batch_size: int = 4096
    """Snippets of each side (data, policy) per minibatch."""
    gradient_penalty: float = 5.0
    """Weight of the mean squared input gradient on data snippets."""
    buffer_steps: int = 24
    """Policy steps the replay buffer keeps per world (one PPO rollout at 24 steps per env)."""


class MotionPrior:
    """Discriminator, data snippets and the policy's replay buffer; its owner puts it in ``env.learners``.

    ``data`` (N, frames, D): data snippets in raw feature units; ``mean``/``std`` (D,): the feature
    normalization both sides go through. ``num_envs`` worlds write into the replay buffer. ``current``
    returns the worlds' snippets ending at the state just simulated, (num_envs, frames, D) raw, and
    which of them hold ``frames`` steps of one episode, (num_envs,) bool: what the reward scores."""

    def __init__(self, cfg: MotionPriorCfg, data: torch.Tensor, mean: torch.Tensor, std: torch.Tensor,
                 num_envs: int, device, current: Callable[[], tuple[torch.Tensor, torch.Tensor]], seed: int = 0):
        if data.ndim != 3 or data.shape[1] != cfg.frames:
            raise ValueError(f"MotionPrior: data snippets must be (N, frames={cfg.frames}, D), got {tuple(data.shape)}")
        if data.shape[0] < 2:
            raise ValueError(f"MotionPrior: need at least 2 data snippets, got {data.shape[0]}")
        if cfg.frames < 1 or cfg.buffer_steps < 1 or cfg.batch_size < 1 or cfg.updates_per_iteration < 0:
            raise ValueError(f"MotionPrior: frames, buffer_steps and batch_size must be >= 1 and "
                             f"updates_per_iteration >= 0, got {cfg}")
        self.cfg, self.device = cfg, torch.device(device)
        self.current = current
        self.mean, self.std = mean.to(self.device), std.to(self.device)
        self.data = self.normalize(data.to(self.device))
        """(N, frames * D) normalized data snippets."""
        dim = self.data.shape[1]
        # Its own seed for the initial weights (the same on every rank), leaving the caller's stream as it was.
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            layers, width = [], dim
            for h in cfg.hidden:
                layers += [nn.Linear(width, h), nn.ReLU()]
                width = h
            layers.append(nn.Linear(width, 1))
            self.net = nn.Sequential(*layers).to(self.device)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=cfg.learning_rate)
        self._synced = False
        self.buffer = torch.zeros(cfg.buffer_steps, num_envs, dim, device=self.device)
        """(buffer_steps, num_envs, frames * D) the policy's recent normalized snippets."""
        self.buffer_valid = torch.zeros(cfg.buffer_steps, num_envs, dtype=torch.bool, device=self.device)
        self.pointer = torch.zeros(1, dtype=torch.long, device=self.device)
        """(1,) next buffer row; on the device so a captured step advances it."""
        # The sampler of the updates: its own generator, so training the prior draws nothing from the
        # env's default generator (a captured step replays that one's state).
        self.generator = torch.Generator(device=self.device)
        self.generator.manual_seed(seed)

    def normalize(self, snippet: torch.Tensor) -> torch.Tensor:
        """(n, frames, D) raw -> (n, frames * D) normalized."""
        return ((snippet - self.mean) / self.std).flatten(1)

    def score(self, snippet: torch.Tensor) -> torch.Tensor:
        """(n,) discriminator output on raw snippets (n, frames, D): ~+1 for data, ~-1 for the policy."""
        return self.net(self.normalize(snippet)).squeeze(-1)

    def reward(self, snippet: torch.Tensor) -> torch.Tensor:
        """(n,) in [0, 1]: the least-squares GAN reward of raw snippets (n, frames, D)."""
        d = self.score(snippet)
        return (1.0 - 0.25 * (d - 1.0).square()).clamp_min(0.0)

    def record(self, snippet: torch.Tensor, valid: torch.Tensor) -> None:
        """Write the worlds' current raw snippets (num_envs, frames, D) into the replay buffer; ``valid``
        (num_envs,) says which hold ``frames`` steps of one episode. In place, no host sync."""
        self.buffer.index_copy_(0, self.pointer, self.normalize(snippet)[None])
        self.buffer_valid.index_copy_(0, self.pointer, valid[None])
        self.pointer.add_(1).remainder_(self.cfg.buffer_steps)

    def _sample(self, pool: torch.Tensor, n: int) -> torch.Tensor:
        return pool[torch.randint(pool.shape[0], (n,), device=self.device, generator=self.generator)]

    def loss(self, data: torch.Tensor, policy: torch.Tensor) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Least-squares GAN loss with the data-side gradient penalty, on normalized (n, frames * D) batches."""
        data = data.detach().requires_grad_(True)
        d_data, d_policy = self.net(data).squeeze(-1), self.net(policy.detach()).squeeze(-1)
        (grad,) = torch.autograd.grad(d_data.sum(), data, create_graph=True)
        penalty = grad.square().sum(-1).mean()
        adversarial = (d_data - 1.0).square().mean() + (d_policy + 1.0).square().mean()
        total = adversarial + self.cfg.gradient_penalty * penalty
        return total, {"loss": adversarial.detach(), "gradient_penalty": penalty.detach(),
                       "d_data": d_data.detach().mean(), "d_policy": d_policy.detach().mean()}

    def update(self) -> dict[str, float]:
        """Train the discriminator on the buffer's valid snippets against data; mean stats of the steps.

        Runs once per PPO iteration, outside the step (one host sync to gather the valid snippets)."""
        policy_pool = self.buffer[self.buffer_valid]
        distributed = torch.distributed.is_available() and torch.distributed.is_initialized()
        empty = torch.tensor(float(policy_pool.shape[0] == 0), device=self.device)
        if distributed:
            # Every rank must take the same number of steps (each one all-reduces): skip on all or none.
            torch.distributed.all_reduce(empty, op=torch.distributed.ReduceOp.MAX)
        if empty.item() > 0 or self.cfg.updates_per_iteration == 0:
            return {}
        if distributed and not self._synced:
            # Ranks seed their envs apart (and this prior with them): start every rank from rank 0's weights.
            for p in self.net.parameters():
                torch.distributed.broadcast(p.data, src=0)
            self._synced = True
        sums: dict[str, torch.Tensor] = {}
        for _ in range(self.cfg.updates_per_iteration):
            loss, stats = self.loss(self._sample(self.data, self.cfg.batch_size),
                                    self._sample(policy_pool, self.cfg.batch_size))
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if distributed:
                # Every rank keeps the same discriminator: average the gradients of their own rollouts.
                world = torch.distributed.get_world_size()
                for p in self.net.parameters():
                    torch.distributed.all_reduce(p.grad)
                    p.grad /= world
            self.optimizer.step()
            for k, v in stats.items():
                sums[k] = sums.get(k, 0.0) + v
        n = self.cfg.updates_per_iteration
        return {k: float(v) / n for k, v in sums.items()}

    def state_dict(self) -> dict:
        return {"net": self.net.state_dict(), "optimizer": self.optimizer.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.net.load_state_dict(state["net"])
        self.optimizer.load_state_dict(state["optimizer"])


def motion_prior_reward(env: LeggedEnv, name: str = "motion_prior") -> torch.Tensor:
    """(num_envs,) in [0, 1]: how much the world's current snippet looks like data to the prior
    ``env.learners[name]``; 0 until the episode holds a whole snippet (``MotionPrior.current``)."""
    prior = env.learners[name]
    snippet, valid = prior.current()
    return prior.reward(snippet) * valid
