"""jump-mini_cheetah builds and steps on CPU; its start state, obstacle, rewards and landing verdict."""

import math

import pytest
import torch

from legged_lab.runner import load_run_cfg, make_env
from tasks.jumping import mdp
from tasks.jumping.env_cfg import TRACKING


@pytest.fixture(scope="module")
def env():
    cfg = load_run_cfg(["task=jump-mini_cheetah", "env.num_envs=4", "device=cpu", "seed=3"])
    return make_env(cfg)


def test_registered_both_robots():
    from legged_lab.registry import get

    for name in ("jump-mini_cheetah", "jump-go1"):
        assert get(name).env_cfg is not None


def test_start_state_obstacle_and_step(env):
    ref = env.command
    env.reset()
    # every world starts in frame 0 of its jump: standing where the plan starts, at rest
    rows = ref.rows(0)
    torch.testing.assert_close(env.sim.qpos, ref.qpos_ref[rows])
    assert torch.all(ref.k == 0)
    torch.testing.assert_close(ref.command, ref.library_commands[ref.jump])
    obs, rew, done, extras = env.step(torch.zeros(env.num_envs, env.num_actions))
    assert torch.all(ref.k == 1)
    # the obstacle box of each world sits where its command puts it (buried when the height is 0)
    oid = env.mj_model.body("jump_obstacle").id
    torch.testing.assert_close(env.sim.xpos[:, oid], ref.obstacle_pos[ref.jump])
    assert obs["policy"].shape[0] == env.num_envs and torch.isfinite(obs["policy"]).all()
    bound = sum(w for w, _ in TRACKING.values()) + 1.0  # + orientation; per second
    assert torch.isfinite(rew).all() and torch.all(rew <= bound * env.dt + 1e-6)


def test_landing_verdict(env):
    """At the jump's final reference state the robot has landed; 0.3 m short of it, it has not."""
    ref = env.command
    env.reset()
    last = ref.jump * ref.T + ref.length[ref.jump] - 1
    b = env.base_qpos_adr
    env.sim.qpos.copy_(ref.qpos_ref[last])
    env.update_state(contacts=False)
    ok = mdp.landed(env, landing_tol=0.12, yaw_tol=0.35, min_height=0.15)
    assert ok.all()
    env.sim.qpos[:, b] -= 0.3
    env.update_state(contacts=False)
    assert not mdp.landed(env, landing_tol=0.12, yaw_tol=0.35, min_height=0.15).any()


def test_episode_ends_at_the_jump_end(env):
    ref = env.command
    env.reset()
    ref.read_success(clear=True)
    ref.k.copy_(ref.length[ref.jump] - 2)  # one step before the end
    _, _, done, extras = env.step(torch.zeros(env.num_envs, env.num_actions))
    assert done.all() and extras["time_outs"].all()
    counts = ref.read_success()
    assert counts["episodes"] == env.num_envs
    assert torch.all(ref.k == 0)  # the ended worlds were reset to take-off preparation
    assert not math.isnan(counts["success_rate"])


def test_standing_still_through_a_jump_ends_the_episode_as_a_failure(env):
    """A robot that stays at the start while its plan moves on strays past MAX_BASE_POS_ERROR; the
    episode ends there (not as a time-out) and counts as a failed jump."""
    from tasks.jumping.env_cfg import MAX_BASE_POS_ERROR

    ref = env.command
    env.reset()
    assert not mdp.off_reference(env, MAX_BASE_POS_ERROR).any()  # at frame 0 the robot is on its plan
    ref.read_success(clear=True)
    start_qpos = env.sim.qpos.clone()
    ended_off_plan = torch.zeros(env.num_envs, dtype=torch.bool)
    for _ in range(int(ref.length.max())):
        env.sim.qpos.copy_(torch.where(ended_off_plan.unsqueeze(-1), env.sim.qpos, start_qpos))
        env.sim.qvel.zero_()
        env.update_state(contacts=False)
        off = mdp.off_reference(env, MAX_BASE_POS_ERROR) & ~ended_off_plan
        _, _, done, extras = env.step(torch.zeros(env.num_envs, env.num_actions))
        assert torch.all(done[off]) and not extras["time_outs"][off].any()
        ended_off_plan |= off
        if ended_off_plan.all():
            break
    assert ended_off_plan.all(), "every jump moves the base more than MAX_BASE_POS_ERROR"
    counts = ref.read_success()
    assert counts["episodes"] >= env.num_envs and counts["successes"] == 0


def test_go1_builds_and_steps():
    cfg = load_run_cfg(["task=jump-go1", "env.num_envs=2", "device=cpu"])
    go1 = make_env(cfg)
    assert go1.command.library.meta["robot"] == "go1"
    obs, rew, done, _ = go1.step(torch.zeros(go1.num_envs, go1.num_actions))
    assert torch.isfinite(rew).all() and torch.isfinite(obs["policy"]).all()
