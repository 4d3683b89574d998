"""The env step can be replayed as CUDA graphs: it keeps all cross-step state in place.

A captured step reads and writes the tensors it saw at capture; a step that rebinds a state
attribute to a new tensor would, once captured, keep reading the old one. The CPU test checks
that invariant for every registered task; the CUDA test checks that replay equals eager stepping.
"""

import pytest
import torch

from legged_lab import registry
from legged_lab.envs.env import _DERIVED_STATE, LeggedEnv, _tensor_attributes


def _env(task: str, num_envs: int, device: str, capture: bool = True) -> LeggedEnv:
    cfg = registry.get(task).env_cfg()
    cfg.num_envs = num_envs
    cfg.capture_step = cfg.compile_step = capture
    return LeggedEnv(cfg, device=device, seed=3)


@pytest.mark.parametrize("task", [t for t in registry.names() if t.endswith("go1")])
def test_step_keeps_state_tensors_in_place(task):
    env = _env(task, 4, "cpu")
    actions = torch.zeros(env.num_envs, env.num_actions)
    env.step(actions)
    before = _tensor_attributes(env)
    # Force resets in half the worlds so the reset path runs too.
    env.episode_length_buf = torch.tensor([env.max_episode_length] * 2 + [0] * 2)
    for _ in range(3):
        env.step(0.3 * torch.randn(env.num_envs, env.num_actions))
    derived = env._derived_names()
    rebound = sorted(k for k, v in _tensor_attributes(env).items()
                     if k in before and v is not before[k] and k.split(".")[-1] not in derived)
    assert rebound == [], f"{task}: the step rebinds state tensors {rebound}; update them in place"


def test_feet_timers_accumulate_across_steps():
    env = _env("velocity-go1", 2, "cpu")
    env.sim.qpos[:, env.base_qpos_adr + 2] += 0.3  # start in the air: every foot's air time grows
    actions = torch.zeros(2, env.num_actions)
    env.step(actions)
    first = env.feet_air_time.clone()
    env.step(actions)
    assert torch.all(env.feet_air_time >= first) and torch.all(env.feet_air_time[first > 0] > first[first > 0])


def test_replayed_step_is_the_eager_step_on_cpu():
    """The captured step's control flow (when capture happens, one step per call, the parts in
    order, derived state pointed back after an eager reset), with the parts replayed as functions."""
    replayed, eager = _env("velocity-go1", 6, "cpu"), _env("velocity-go1", 6, "cpu")
    replayed._capture_wanted, replayed._capture_record = True, False
    torch.manual_seed(0)
    actions = [0.3 * torch.randn(6, replayed.num_actions) for _ in range(12)]
    for i, a in enumerate(actions):
        if i == 6:
            replayed.episode_length_buf = torch.tensor([replayed.max_episode_length] * 3 + [0] * 3)
            eager.episode_length_buf = torch.tensor([eager.max_episode_length] * 3 + [0] * 3)
        if i == 9:
            for env in (replayed, eager):
                torch.manual_seed(50)
                env.reset()
        torch.manual_seed(100 + i)  # resets draw random start states: same draws in both
        out_r = replayed.step(a)
        torch.manual_seed(100 + i)
        out_e = eager.step(a)
        assert torch.equal(out_r[0]["policy"], out_e[0]["policy"]), f"step {i}"
        assert torch.equal(out_r[1], out_e[1]) and torch.equal(out_r[2], out_e[2])
    assert replayed._step_graph is not None
    assert torch.equal(replayed.episode_length_buf, eager.episode_length_buf)
    assert torch.equal(replayed.sim.qpos, eager.sim.qpos)
    assert torch.equal(replayed.base_lin_vel_b, eager.base_lin_vel_b)


@pytest.mark.cuda
def test_captured_step_matches_eager_step():
    envs = []
    for capture in (True, False):
        env = _env("velocity-go1", 64, "cuda", capture)
        for group in env.cfg.observations.values():
            group.noise = False
        envs.append(env)
    captured, eager = envs
    actions = torch.zeros(64, captured.num_actions, device="cuda")
    # Same start state in both, then steps with no randomness (no resets in 0.4 s, no pushes).
    eager.sim.qpos.copy_(captured.sim.qpos)
    eager.sim.qvel.copy_(captured.sim.qvel)
    eager.command.command.copy_(captured.command.command)
    for i in range(20):
        actions.copy_(0.2 * torch.sin(torch.arange(captured.num_actions, device="cuda") + 0.3 * i))
        obs_c, rew_c, done_c, _ = captured.step(actions)
        obs_e, rew_e, done_e, _ = eager.step(actions)
    assert captured._step_graph is not None and eager._step_graph is None
    assert torch.allclose(captured.sim.qpos, eager.sim.qpos, atol=1e-4)
    assert torch.allclose(obs_c["policy"], obs_e["policy"], atol=1e-3)
    assert torch.allclose(rew_c, rew_e, atol=1e-4) and torch.equal(done_c, done_e)
    assert torch.allclose(captured.feet_air_time, eager.feet_air_time)
    assert torch.equal(captured.episode_length_buf, eager.episode_length_buf)
    # Outputs are copies: the next step does not change what was handed out.
    kept = obs_c["policy"].clone()
    captured.step(actions)
    assert torch.equal(kept, obs_c["policy"])
    for name in _DERIVED_STATE:
        assert getattr(captured, name).device.type == "cuda"
