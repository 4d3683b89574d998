"""experiments/latent/imitation.py, bc_probe.py: the reference controller's torques as latent-style-go1's PD actions."""

import numpy as np
import pytest
import torch

from legged_lab.runner import load_run_cfg, make_env


def test_pd_action_gives_back_the_torque(experiment_script):
    im = experiment_script("experiments/latent/imitation.py")
    g = torch.Generator().manual_seed(0)
    q, qd, tau = (torch.randn(5, 12, generator=g) for _ in range(3))
    kp, kd = torch.full((12,), 25.0), torch.full((12,), 0.6)
    default, scale = torch.linspace(-1.8, 0.9, 12), 0.25
    action = im.pd_action(q, qd, 10 * tau, kp, kd, default, scale)
    assert torch.allclose(kp * (default + scale * action - q) - kd * qd, 10 * tau, atol=1e-4)


class _Tiny(torch.nn.Module):
    """An actor as fit_actor sees one: a TensorDict of groups in, actions out, weights under ``mlp``."""

    def __init__(self):
        super().__init__()
        self.mlp = torch.nn.Sequential(torch.nn.Linear(4, 32), torch.nn.ELU(), torch.nn.Linear(32, 2))

    def forward(self, obs):
        return self.mlp(obs["policy"])


def test_fit_actor_learns_the_targets_and_the_anchor_keeps_the_rest(experiment_script):
    im = experiment_script("experiments/latent/imitation.py")
    g = torch.Generator().manual_seed(1)
    taught = torch.randn(512, 4, generator=g) + 2.0  # the states being taught
    kept = torch.randn(512, 4, generator=g) - 2.0  # the states whose outputs should stay
    target = torch.stack([taught[:, 0] - taught[:, 1], taught[:, 2] * 0.5], -1)
    drift = {}
    for weight in (0.0, 1.0):
        torch.manual_seed(0)
        actor = _Tiny()
        before = im.act(actor, kept).detach()
        fit = im.fit_actor(actor, taught, target, kept, weight, epochs=60, lr=3e-3, batch=128)
        assert fit["fit_mse_after"] < 0.1 * fit["fit_mse_before"]
        drift[weight] = float((im.act(actor, kept).detach() - before).pow(2).mean())
        assert abs(drift[weight] - fit["anchor_mse_after"]) < 1e-6
    assert drift[1.0] < 0.2 * drift[0.0]


def test_logged_torques_as_pd_actions_replay_the_reference_pace(experiment_script, style_file):
    """The conversion bc_probe.py and dagger_probe.py rely on: the reference controller's logged
    torques, turned into PD targets, drive the task's env along the logged pace open loop; the
    default-pose target from the same states does not."""
    from legged_lab.robots import get_robot
    from tools.reference.commands import ROBOT_RANGES, CommandSchedule
    from tools.reference.gait import get_gait
    from tools.reference.rollout import Rollout, RolloutCfg

    duration = 2.0
    log = Rollout(get_robot("go1"), get_gait("pace"), cfg=RolloutCfg(duration=duration)).run(
        CommandSchedule(ROBOT_RANGES["go1"], duration, seed=0, fixed=(0.3, 0.0, 0.0)))
    assert log["episode"][-1] == 0  # the controller itself did not fall
    bc = experiment_script("experiments/latent/bc_probe.py")
    env = make_env(load_run_cfg(["task=latent-style-go1", "env.num_envs=2", "device=cpu", "seed=0",
                                 f"env.commands.style_file={style_file}", "env.commands.start_from_data=0.0"]))
    kp, kd = env.actuator.kp_default[0], env.actuator.kd_default[0]
    default = env.default_joint_pos.reshape(-1, env.num_actions)[0]
    labels, same = bc.action_labels(log, kp, kd, default, float(env.action_scale), 2)
    start, horizon = 50, 20  # from 1 s in (the gait under way), 0.4 s: more than a pace cycle
    assert same[start : start + horizon + 1].all()
    logged_q = torch.as_tensor(log["joint_pos"], dtype=torch.float32)
    rmse = {}
    for name in ("labels", "default pose"):
        env.reset()
        bc.set_states(env, log, torch.full((2,), 2 * start).numpy(), labels[start - 1].expand(2, -1))
        err = []
        for h in range(horizon):
            action = labels[start + h].expand(2, -1) if name == "labels" else torch.zeros(2, 12)
            _, _, done, _ = env.step(action)
            assert not done.any()
            err.append((env.joint_pos - logged_q[2 * (start + h + 1)]).pow(2).mean().sqrt())
        rmse[name] = float(torch.stack(err).mean())
    assert rmse["labels"] < 0.05  # rad
    assert rmse["default pose"] > 3 * rmse["labels"]


def test_expert_clocks_follow_contacts_that_stay_off_their_plan(experiment_script, style_file):
    """dagger_probe.Experts.sync_clocks: a clock moves only after its plan was wrong on two feet or
    more for ``sync_after`` steps, to the nearest phase whose plan matches the contacts."""
    dagger = experiment_script("experiments/latent/dagger_probe.py")
    env = make_env(load_run_cfg(["task=latent-style-go1", "env.num_envs=2", "device=cpu", "seed=0",
                                 f"env.commands.style_file={style_file}"]))
    experts = dagger.Experts(env, "pace")
    gait = experts.ctrl[0].gait
    experts.clock[:] = 0.1 * gait.period
    on_plan = gait.contact(experts.clock[0])
    opposite = gait.contact(experts.clock[0] + 0.5 * gait.period)  # pace: the other lateral pair in stance
    assert (on_plan != opposite).sum() >= 2
    contact = np.stack([on_plan, opposite])  # world 0 on its plan, world 1 in the opposite phase
    for _ in range(experts.sync_after - 1):
        assert experts.sync_clocks(contact) == 0
    assert experts.sync_clocks(contact) == 1
    assert experts.clock[0] == pytest.approx(0.1 * gait.period)
    assert (gait.contact(experts.clock[1]) == opposite).all()
    shift = (experts.clock[1] - 0.1 * gait.period) / gait.period % 1.0
    assert min(shift, 1 - shift) <= 0.5
    assert experts.sync_clocks(contact) == 0  # on plan now
