"""agent.max_noise_std reaches rsl-rl's Gaussian action distribution as the ceiling of its learned std,
and the runner keeps the std's gradient alive at that ceiling."""

import torch
from rsl_rl.modules.distribution import GaussianDistribution

from legged_lab.agent import AgentCfg
from legged_lab.runner import Runner
from legged_lab.runner.ppo import _project_noise_std
from legged_lab.train import main as train_main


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


def test_a_std_projected_onto_the_ceiling_keeps_its_gradient():
    dist = _distribution(AgentCfg(init_noise_std=0.5, max_noise_std=0.8))
    with torch.no_grad():
        dist.std_param.copy_(torch.tensor([0.3, 0.8, 5.0]))
    _project_noise_std(torch.nn.Sequential(dist))
    assert torch.equal(dist.std_param.detach(), torch.tensor([0.3, 0.8, 0.8]))
    dist.update(torch.zeros(2, 3))
    dist.entropy.sum().backward()  # a loss that asks for less noise everywhere (descent lowers the std)
    assert (dist.std_param.grad > 0).all()  # at the bound too, where plain clamping had passed none


def test_training_brings_a_std_above_the_ceiling_back_under_it(tmp_path, monkeypatch):
    """A std parameter past max_noise_std (as a checkpoint from before the bound could hold) is
    put on the bound after the first update and can move below it afterwards."""
    stds = []
    learn = Runner.learn

    def learn_from_above(self, *args, **kwargs):
        with torch.no_grad():
            self.alg.actor.distribution.std_param.fill_(1.5)
        learn(self, *args, **kwargs)
        stds.append(self.alg.actor.distribution.std_param.detach().clone())

    monkeypatch.setattr(Runner, "learn", learn_from_above)
    assert train_main(["task=velocity-go1", "device=cpu", "env.num_envs=4", "agent.max_iterations=3",
                       "agent.num_steps_per_env=8", "agent.max_noise_std=1.0", f"log_root={tmp_path}",
                       "eval_steps=0", "seed=3"]) == 0
    assert stds[0].max() <= 1.0
    assert stds[0].min() < 1.0  # without the projection every joint stayed at 1.5, its gradient zero


def test_min_noise_std_is_the_floor_of_the_std_sampled_and_learned():
    dist = _distribution(AgentCfg(init_noise_std=1.0, min_noise_std=0.6))
    with torch.no_grad():
        dist.std_param.copy_(torch.tensor([0.2, 0.6, 3.0]))  # below, at and above the floor; no ceiling
    dist.update(torch.zeros(2, 3))
    assert torch.allclose(dist.std, torch.tensor([[0.6, 0.6, 3.0]] * 2))
    _project_noise_std(torch.nn.Sequential(dist))
    assert torch.equal(dist.std_param.detach(), torch.tensor([0.6, 0.6, 3.0]))


def test_training_with_a_floor_raises_a_collapsed_std(tmp_path, monkeypatch):
    """A policy whose std has collapsed (as in a long training's checkpoint, resumed) explores at the floor again
    from the first rollout, and the learned parameter is on the floor after the first update."""
    sampled_std, learned_std = [], []
    learn = Runner.learn

    def learn_collapsed(self, *args, **kwargs):
        dist = self.alg.actor.distribution
        with torch.no_grad():
            dist.std_param.fill_(0.2)
        original_update = dist.update

        def update(mean_obs, *a, **k):
            original_update(mean_obs, *a, **k)
            sampled_std.append(dist.std.detach().min().item())

        monkeypatch.setattr(dist, "update", update)
        learn(self, *args, **kwargs)
        learned_std.append(dist.std_param.detach().clone())

    monkeypatch.setattr(Runner, "learn", learn_collapsed)
    assert train_main(["task=velocity-go1", "device=cpu", "env.num_envs=4", "agent.max_iterations=2",
                       "agent.num_steps_per_env=8", "agent.min_noise_std=0.6", f"log_root={tmp_path}",
                       "eval_steps=0", "seed=3"]) == 0
    assert sampled_std and min(sampled_std) >= 0.6 - 1e-6  # the 0.2 parameter never reached the samples
    assert learned_std[0].min() >= 0.6 - 1e-6
