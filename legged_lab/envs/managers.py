"""Managers: each holds a dict of terms, evaluates them over all worlds and keeps their logs.

A term is a plain function ``func(env, **params) -> (num_envs,)`` tensor (observation terms
return (num_envs, dim)). Managers never loop over worlds and never read a value to the host.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from legged_lab.envs.cfg import EventTermCfg, ObsGroupCfg, RewardTermCfg, TerminationTermCfg

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv


def _check(terms: dict, kind: str) -> None:
    for name, term in terms.items():
        if term.func is None:
            raise ValueError(f"{kind} term {name!r} has no func")


class ObservationManager:
    def __init__(self, env: LeggedEnv, groups: dict[str, ObsGroupCfg]):
        self.env, self.groups = env, groups
        for group in groups.values():
            _check(group.terms, "observation")
        self.dims: dict[str, dict[str, int]] = {}
        for gname, group in groups.items():
            self.dims[gname] = {n: int(t.func(env, **t.params).shape[-1]) for n, t in group.terms.items()}

    def group_dim(self, group: str) -> int:
        return sum(self.dims[group].values())

    def compute(self) -> dict[str, torch.Tensor]:
        """{group: (num_envs, group_dim)} observations."""
        out = {}
        for gname, group in self.groups.items():
            parts = []
            for term in group.terms.values():
                value = term.func(self.env, **term.params)
                if group.noise and term.noise > 0:
                    value = value + (2.0 * torch.rand_like(value) - 1.0) * term.noise
                value = value * term.scale
                if term.clip is not None:
                    value = value.clamp(-term.clip, term.clip)
                parts.append(value)
            out[gname] = torch.cat(parts, dim=-1)
        return out

    def layout(self, group: str = "policy") -> list[dict]:
        """The observation layout of policy.md: [{name, dim, scale, clip?, params?}] in order."""
        items = []
        for key, term in self.groups[group].terms.items():
            item = {"name": term.name or key, "dim": self.dims[group][key], "scale": term.scale}
            if term.clip is not None:
                item["clip"] = term.clip
            params = {k: v for k, v in term.params.items() if isinstance(v, (int, float, str, bool, list))}
            if params:
                item["params"] = params
            items.append(item)
        return items


class RewardManager:
    def __init__(self, env: LeggedEnv, terms: dict[str, RewardTermCfg]):
        _check(terms, "reward")
        self.env, self.terms = env, {n: t for n, t in terms.items() if t.weight != 0.0}
        n = env.num_envs
        self.episode_sums = {name: torch.zeros(n, device=env.device) for name in self.terms}
        self.step_reward = torch.zeros(n, device=env.device)

    def compute(self, dt: float) -> torch.Tensor:
        """(num_envs,) reward of this step; each weighted term is added to its episode sum."""
        self.step_reward.zero_()
        for name, term in self.terms.items():
            value = term.func(self.env, **term.params) * (term.weight * dt)
            self.step_reward += value
            self.episode_sums[name] += value
        return self.step_reward


class TerminationManager:
    def __init__(self, env: LeggedEnv, terms: dict[str, TerminationTermCfg]):
        _check(terms, "termination")
        self.env, self.terms = env, terms
        n = env.num_envs
        self.terminated = torch.zeros(n, dtype=torch.bool, device=env.device)
        self.time_outs = torch.zeros(n, dtype=torch.bool, device=env.device)
        self.term_dones = {name: torch.zeros(n, dtype=torch.bool, device=env.device) for name in terms}

    def compute(self) -> torch.Tensor:
        """(num_envs,) bool: the episode ends (failure or time-out)."""
        self.terminated.zero_()
        self.time_outs.zero_()
        for name, term in self.terms.items():
            done = term.func(self.env, **term.params).bool()
            self.term_dones[name] = done
            if term.time_out:
                self.time_outs |= done
            else:
                self.terminated |= done
        return self.terminated | self.time_outs


class EventManager:
    def __init__(self, env: LeggedEnv, terms: dict[str, EventTermCfg]):
        _check(terms, "event")
        for name, term in terms.items():
            if term.mode not in ("startup", "reset", "interval"):
                raise ValueError(f"event {name!r}: mode {term.mode!r}; expected startup, reset or interval")
        self.env, self.terms = env, terms
        self.time_left = {
            name: self._draw(term, torch.ones(env.num_envs, dtype=torch.bool, device=env.device))
            for name, term in terms.items() if term.mode == "interval"
        }

    def _draw(self, term: EventTermCfg, mask: torch.Tensor) -> torch.Tensor:
        lo, hi = term.interval_s
        return lo + (hi - lo) * torch.rand(self.env.num_envs, device=self.env.device)

    def apply(self, mode: str, mask: torch.Tensor, dt: float = 0.0) -> None:
        """Run the events of ``mode`` on the worlds in ``mask`` (num_envs,) bool."""
        for name, term in self.terms.items():
            if term.mode != mode:
                continue
            if mode == "interval":
                left = self.time_left[name]
                left -= dt
                due = mask & (left <= 0)
                term.func(self.env, due, **term.params)
                left.copy_(torch.where(due, self._draw(term, due), left))
            else:
                term.func(self.env, mask, **term.params)
