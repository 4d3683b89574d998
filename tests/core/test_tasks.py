"""Every registered task builds with a few worlds, resets and steps; shapes match; all finite."""

import pytest
import torch

from legged_lab import registry
from legged_lab.envs.env import LeggedEnv


@pytest.mark.parametrize("task", registry.names())
def test_task_builds_resets_and_steps(task):
    cfg = registry.get(task).env_cfg()
    cfg.num_envs = 3
    env = LeggedEnv(cfg, device="cpu", seed=0)
    obs = env.reset()
    for group in cfg.observations:
        assert obs[group].shape == (3, env.observations.group_dim(group))
    layout_dim = sum(t["dim"] for t in env.observation_layout("policy"))
    assert layout_dim == obs["policy"].shape[1]
    gen = torch.Generator().manual_seed(0)
    for _ in range(20):
        actions = 0.3 * torch.randn(3, env.num_actions, generator=gen)
        obs, reward, done, extras = env.step(actions)
        assert reward.shape == (3,) and done.shape == (3,) and extras["time_outs"].shape == (3,)
        for value in obs.values():
            assert torch.isfinite(value).all()
        assert torch.isfinite(reward).all()
        assert all(torch.isfinite(torch.as_tensor(v)).all() for v in extras["log"].values())
    assert env.check_health()["overflow_worlds"] == 0


def test_nonfinite_world_is_reset_and_counted():
    cfg = registry.get("velocity-go1").env_cfg()
    cfg.num_envs = 2
    env = LeggedEnv(cfg, device="cpu", seed=0)
    env.sim.qvel[1, :] = float("nan")
    obs, reward, done, extras = env.step(torch.zeros(2, env.num_actions))
    # world 1 blew up: it is reset and counted, world 0 goes on.
    assert bool(done[1]) and not bool(done[0])
    assert extras["log"]["Health/nonfinite_resets"].item() == 1
    assert torch.isfinite(obs["policy"]).all() and torch.isfinite(reward).all()
    assert torch.isfinite(env.sim.qpos).all()


def test_time_out_is_reported_separately():
    cfg = registry.get("velocity-go1").env_cfg()
    cfg.num_envs = 2
    cfg.episode_length_s = 0.04  # two policy steps at 50 Hz
    env = LeggedEnv(cfg, device="cpu", seed=0)
    env.step(torch.zeros(2, env.num_actions))
    _, _, done, extras = env.step(torch.zeros(2, env.num_actions))
    assert done.all() and extras["time_outs"].all()
    assert (env.episode_length_buf == 0).all()


def test_reset_restores_default_pose_in_masked_worlds_only():
    cfg = registry.get("velocity-go1").env_cfg()
    cfg.num_envs = 2
    cfg.events.pop("reset_base")
    cfg.events.pop("reset_joints")
    env = LeggedEnv(cfg, device="cpu", seed=0)
    for _ in range(5):
        env.step(torch.ones(2, env.num_actions))
    before = env.sim.qpos[0].clone()
    mask = torch.tensor([False, True])
    env._reset_worlds(mask)
    assert torch.equal(env.sim.qpos[0], before)
    assert torch.allclose(env.sim.qpos[1], env.default_qpos)
    assert env.episode_length_buf[1] == 0 and env.episode_length_buf[0] == 5


def test_cpu_step_without_resets_matches_one_that_resets_nothing(monkeypatch):
    """On the CPU the MuJoCo Warp reset is skipped when no world is done (it costs ~5 ms of host
    work per call): the step must stay the same as one that calls it with an all-false mask."""
    import mujoco_warp as mjw

    from legged_lab.envs import env as env_module

    calls = []
    real_reset = mjw.reset_data

    def counting_reset(*args, **kwargs):
        calls.append(int(kwargs["reset"].numpy().sum()))
        return real_reset(*args, **kwargs)

    monkeypatch.setattr(env_module.mjw, "reset_data", counting_reset)
    envs = []
    for skip in (True, False):
        cfg = registry.get("velocity-go1").env_cfg()
        cfg.num_envs = 3
        env = LeggedEnv(cfg, device="cpu", seed=4)
        env._skip_idle_sim_reset = skip  # False: the GPU's path, which always calls it
        envs.append(env)
    calls.clear()
    torch.manual_seed(0)
    actions = [0.3 * torch.randn(3, envs[0].num_actions) for _ in range(4)]
    for i, a in enumerate(actions):
        if i == 2:
            for env in envs:
                env.episode_length_buf = torch.tensor([env.max_episode_length, 0, 0])
        torch.manual_seed(10 + i)
        skipped = envs[0].step(a)
        torch.manual_seed(10 + i)
        called = envs[1].step(a)
        assert torch.equal(skipped[0]["critic"], called[0]["critic"]) and torch.equal(skipped[1], called[1])
    assert torch.equal(envs[0].sim.qpos, envs[1].sim.qpos)
    # the skipping env called it once, on the step with a done world; the other on every step
    assert sorted(calls) == [0, 0, 0, 1, 1]


def test_contact_overflow_is_detected_and_reported():
    import warnings

    from legged_lab.envs.vecenv import RslRlVecEnv

    cfg = registry.get("velocity-go1").env_cfg()
    cfg.num_envs = 2
    cfg.episode_length_s = 0.04
    cfg.robot.nconmax = 1  # four feet on the ground need four contacts per world
    env = LeggedEnv(cfg, device="cpu", seed=0)
    vec = RslRlVecEnv(env)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(vec.max_episode_length):
            vec.step(torch.zeros(2, env.num_actions))
    assert env.check_health()["overflow_worlds"] > 0
    assert any("raise robot.nconmax" in str(w.message) for w in caught)


def test_a_solver_at_its_iteration_limit_is_not_reported_as_an_overflow():
    from legged_lab.sim.simulation import SOLVER_LIMIT_BITS

    def one_solver_iteration(spec):
        spec.option.iterations = 1
        spec.option.ls_iterations = 1

    cfg = registry.get("velocity-go1").env_cfg()
    cfg.num_envs = 2
    cfg.robot.spec_edit = one_solver_iteration
    env = LeggedEnv(cfg, device="cpu", seed=0)
    for _ in range(10):  # past the drop from the spawn height onto the four feet
        env.step(torch.zeros(2, env.num_actions))
    health = env.check_health()
    assert health["solver_limit_worlds"] > 0 and health["overflow_worlds"] == 0
    # The flags are cleared every step: an event counts in its own step, not in every later one.
    assert (env.sim.overflow == 0).all()
    env.sim.overflow.fill_(SOLVER_LIMIT_BITS)
    assert env.sim.solver_limited().all() and not env.sim.overflowed().any()


def test_a_solver_cap_set_in_the_scene_is_counted_not_printed():
    from legged_lab.sim.simulation import SOLVER_LIMIT_BITS

    def two_worlds():
        cfg = registry.get("velocity-go1").env_cfg()
        cfg.num_envs = 2
        return cfg

    default = LeggedEnv(two_worlds(), device="cpu", seed=0)
    assert int(default.sim.model.opt.warn_overflow) & SOLVER_LIMIT_BITS == SOLVER_LIMIT_BITS
    cfg = two_worlds()
    cfg.scene.solver_iterations, cfg.scene.solver_ls_iterations = 1, 1
    env = LeggedEnv(cfg, device="cpu", seed=0)
    mask = int(env.sim.model.opt.warn_overflow)
    assert mask & SOLVER_LIMIT_BITS == 0
    assert mask == int(default.sim.model.opt.warn_overflow) & ~SOLVER_LIMIT_BITS  # buffer overflows still warn
    for _ in range(10):
        env.step(torch.zeros(2, env.num_actions))
    assert env.check_health()["solver_limit_worlds"] > 0


def test_an_unlimited_joint_starts_at_its_default_and_costs_no_limit_penalty():
    """Mini Cheetah's knees are unlimited (MuJoCo stores their range as (0, 0)): the start pose keeps
    their default 1.6 rad, the joint-limit reward ignores them, and the robot stands under zero actions."""
    import numpy as np

    from legged_lab.mdp import rewards
    from legged_lab.runner import load_run_cfg, make_env

    cfg = load_run_cfg(["task=velocity-mini_cheetah", "device=cpu", "env.num_envs=4", "seed=0"])
    env = make_env(cfg)
    knees = [i for i, n in enumerate(env.joint_names) if n.endswith("calf_joint")]
    assert np.isinf(env.joint_pos_limits[knees].numpy()).all()
    env.reset()
    start = env.sim.qpos[:, env.joint_qpos_idx][:, knees]
    assert torch.allclose(start, env.default_joint_pos[knees].expand_as(start) * 1.0, rtol=0.25)  # reset scales 0.8-1.2
    assert torch.equal(rewards.joint_pos_limits(env), torch.zeros(4))
    done_any = torch.zeros(4, dtype=torch.bool)
    for _ in range(50):  # 1 s of zero actions
        done_any |= env.step(torch.zeros(4, env.num_actions))[2]
    assert not done_any.any()
