"""The runner's sync-free episode statistics give rsl-rl's numbers."""

from collections import deque
from types import SimpleNamespace

import torch

from legged_lab.runner.ppo import _sync_free_episode_stats


def _fake_logger(num_envs):
    calls = []
    logger = SimpleNamespace(device="cpu", writer=object(), ep_extras=[], rewbuffer=deque(maxlen=100),
                             lenbuffer=deque(maxlen=100), cur_reward_sum=torch.zeros(num_envs),
                             cur_episode_length=torch.zeros(num_envs))
    logger.process_env_step = lambda *a, **k: calls.append("rsl-rl step")
    logger.log = lambda *a, **k: calls.append(("log", list(logger.rewbuffer), list(logger.lenbuffer)))
    return logger, calls


def test_episode_means_over_the_iteration_without_per_step_host_work():
    torch.manual_seed(0)
    num_envs, steps = 5, 12
    logger, calls = _fake_logger(num_envs)
    _sync_free_episode_stats(logger)
    rewards = torch.rand(steps, num_envs)
    dones = torch.rand(steps, num_envs) < 0.25
    # what rsl-rl collects: the return and length of every episode that ends
    returns, lengths, cur, length = [], [], torch.zeros(num_envs), torch.zeros(num_envs)
    for t in range(steps):
        cur += rewards[t]
        length += 1
        for i in torch.nonzero(dones[t]).flatten().tolist():
            returns.append(cur[i].item())
            lengths.append(length[i].item())
        cur[dones[t]] = 0
        length[dones[t]] = 0
        logger.process_env_step(rewards[t], dones[t].long(), {"log": {"x": torch.tensor(1.0)}})
    logger.log(it=0)
    assert len(returns) > 2
    (_, rew, lens), = [c for c in calls if c[0] == "log"]
    assert abs(rew[0] - sum(returns) / len(returns)) < 1e-5 and lens[0] == sum(lengths) / len(lengths)
    assert len(logger.ep_extras) == steps and "rsl-rl step" not in calls
    assert torch.allclose(logger.cur_reward_sum, cur) and torch.equal(logger.cur_episode_length, length)
    # an iteration in which no episode ends keeps the previous figure
    logger.process_env_step(torch.zeros(num_envs), torch.zeros(num_envs, dtype=torch.long), {})
    logger.log(it=1)
    assert calls[-1][1] == rew


def test_intrinsic_rewards_keep_rsl_rl_path():
    logger, calls = _fake_logger(3)
    _sync_free_episode_stats(logger)
    logger.process_env_step(torch.zeros(3), torch.zeros(3), {}, intrinsic_rewards=torch.zeros(3))
    assert calls == ["rsl-rl step"]
