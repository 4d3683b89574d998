"""agent.max_noise_std reaches rsl-rl's Gaussian action distribution as the ceiling of its learned std."""

import torch
from rsl_rl.modules.distribution import GaussianDistribution

from legged_lab.agent import AgentCfg


def _distribution(cfg: AgentCfg, dim: int = 3) -> GaussianDistribution:
    spec = dict(cfg.to_runner_dict()["actor"]["distribution_cfg"])
    assert spec.pop("class_name") == "GaussianDistribution"
    return GaussianDistribution(dim, **spec)


def test_the_learned_std_never_passes_max_noise_std():
    dist = _distribution(AgentCfg(init_noise_std=0.5, max_noise_std=0.8))
    with torch.no_grad():
        dist.std_param.copy_(torch.tensor([0.3, 0.8, 5.0]))  # below, at and far above the ceiling
    dist.update(torch.zeros(2, 3))
    assert torch.allclose(dist.std, torch.tensor([[0.3, 0.8, 0.8]] * 2))
    # The entropy bonus cannot push a std at the ceiling higher: the clamp passes it no gradient.
    dist.entropy.sum().backward()
    assert dist.std_param.grad[0] > 0 and dist.std_param.grad[2] == 0


def test_without_max_noise_std_the_std_is_unbounded():
    dist = _distribution(AgentCfg(init_noise_std=1.0))
    with torch.no_grad():
        dist.std_param.fill_(50.0)
    dist.update(torch.zeros(1, 3))
    assert torch.allclose(dist.std, torch.full((1, 3), 50.0))
