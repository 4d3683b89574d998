"""Settings that the env or rsl-rl would fail on deep inside, or silently misuse, are refused by the
config check with the key named, before anything is built."""

import pytest

from legged_lab import registry
from legged_lab.agent import agent_error
from legged_lab.envs.cfg import config_error
from legged_lab.train import main as train_main

BASE = ["task=velocity-go1", "device=cpu", "env.num_envs=2", "agent.max_iterations=1", "eval_steps=0"]


@pytest.mark.parametrize("name", registry.names())
def test_every_registered_task_passes_its_own_checks(name):
    spec = registry.get(name)
    assert config_error(spec.env_cfg()) is None
    assert agent_error(spec.agent_cfg()) is None


@pytest.mark.parametrize(("override", "message"), [
    ("env.commands.lin_vel_x=[1,-1]", "env.commands.lin_vel_x: expected [low, high], two numbers with low <= high "
                                      "(m/s), got [1.0, -1.0]"),
    ("env.commands.resampling_time_s=[0,0]", "env.commands.resampling_time_s: expected a positive low end (s)"),
    ("env.commands.standing_fraction=1.5", "env.commands.standing_fraction: expected a share in [0, 1], got 1.5"),
    ("env.actuator.motor_strength=[1.2,0.8]", "env.actuator.motor_strength: expected [low, high], two numbers >= 0"),
    ("env.actuator.delay_steps=[0,5]", "env.actuator.delay_steps: the upper end 5 exceeds "
                                       "env.actuator.max_delay_steps=0"),
    ("env.actuator.delay_steps=[-1,0]", "env.actuator.delay_steps: expected [low, high], two integers >= 0"),
    ("env.actions.clip=-1", "env.actions.clip: expected a positive number, got -1.0"),
    ("env.scene.timestep=0", "env.scene.timestep: expected a positive number, got 0.0"),
    ("env.scene.solver_iterations=0", "env.scene.solver_iterations: expected null (the model's own) or an integer >= 1, got 0"),
    ("env.robot.kp={'.*': -5}", "env.robot.kp['.*']: expected a number >= 0 (N m/rad), got -5"),
    ("env.robot.kp={'FR.*': 5}", "env.robot.kp: no pattern matches joint 'FL_hip_joint'; patterns: ['FR.*']"),
    ("env.robot.torque_limit={'.*': 0}", "env.robot.torque_limit['.*']: expected a positive number (N m), got 0"),
    ("env.terrain.friction=-0.5", "env.terrain: friction and size (m) must be >= 0"),
    ("env.events.push.params.velocity_range=[1.0, -1.0]", "env.events.push.params.velocity_range: expected [low, high]"),
    ("env.events.push.interval_s=[0, 5]", "env.events.push.interval_s: expected a positive low end (s)"),
    ("agent.algorithm.learning_rate=-1", "agent.algorithm.learning_rate: expected a positive number, got -1.0"),
    ("agent.algorithm.num_mini_batches=0", "agent.algorithm.num_mini_batches: expected a positive integer, got 0"),
    ("agent.algorithm.gamma=2", "agent.algorithm.gamma: expected a discount in [0, 1], got 2.0"),
    ("agent.algorithm.schedule=cosine", "agent.algorithm.schedule: expected 'adaptive' or 'fixed', got 'cosine'"),
    ("agent.activation=foo", "agent.activation: Invalid activation function 'foo'"),
    ("agent.logger=foo", "agent.logger: expected one of tensorboard, wandb, neptune, got 'foo'"),
    ("agent.init_noise_std=0", "agent.init_noise_std: expected a positive number, got 0.0"),
    ("agent.max_noise_std=0.5", "agent.max_noise_std: expected null or a number >= agent.init_noise_std (1.0), got 0.5"),
    ("agent.min_noise_std=1.5", "agent.min_noise_std: expected null or a number in (0, agent.init_noise_std (1.0)], got 1.5"),
    ("agent.min_noise_std=0", "agent.min_noise_std: expected null or a number in (0, agent.init_noise_std (1.0)], got 0.0"),
    ("agent.actor_hidden_dims=[]", "agent.actor_hidden_dims: expected a non-empty list of positive layer widths"),
])
def test_bad_setting_is_refused_before_the_env_is_built(override, message, tmp_path, capsys):
    assert train_main([*BASE, f"log_root={tmp_path}", override]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {message}"), err
    assert len(err.strip().splitlines()) == 1 and not list(tmp_path.iterdir())


@pytest.mark.parametrize(("override", "field", "kind"), [
    ("env.robot.foot_bodies=[FR_calf, FR_toe]", "foot_bodies", "bodies"),
    ("env.robot.base_body=torso", "base_body", "bodies"),
    ("env.robot.joint_names=[FR_hip_joint, FX_calf_joint]", "joint_names", "joints"),
])
def test_a_name_missing_from_the_model_is_a_config_error(override, field, kind, tmp_path, capsys):
    assert train_main([*BASE, f"log_root={tmp_path}", override]) == 2
    err = capsys.readouterr().err.strip()
    missing = override.split("=")[1].strip("[]").split(", ")[-1]
    assert err.startswith(f"error: env.robot.{field}: '{missing}' not among the {kind} of ") and "go1.xml" in err
    assert len(err.splitlines()) == 1 and not list(tmp_path.iterdir())


@pytest.mark.parametrize(("task", "override", "message"), [
    ("mimoc-go1", "env.commands.datasets=[/no/such/go1_trot]", "env.commands.datasets: reference dataset "),
    ("mimoc-go1", "env.commands.width=wide", "env.commands.width: expected 'term' or 'element', got 'wide'"),
    ("jump-mini_cheetah", "env.commands.library=/no/such.npz", "env.commands.library: jump library "),
    ("jump-mini_cheetah", "env.rewards.joint_pos.params.std=0", "env.rewards.joint_pos.params.std: expected a positive"),
    ("mimoc-go1", "env.observations.policy.terms.gait_clock.params.period_s=-1",
     "env.observations.policy.terms.gait_clock.params.period_s: expected a positive number"),
    ("jump-mini_cheetah", "env.commands.library=README.md", "env.commands.library: "),
    ("latent-style-go1", "env.commands.planner_k=0", "env.commands.planner_k: expected a positive integer"),
    ("latent-style-go1", "env.commands.library_hold_s=[4, 2]", "env.commands.library_hold_s: expected [low, high]"),
    ("jump-mini_cheetah", "env.commands.max_jumps=-5", "env.commands.max_jumps: expected 0 (all jumps)"),
    ("mimoc-go1", "env.commands.fall_margin_s=-1", "env.commands.fall_margin_s: expected a time >= 0 s"),
])
def test_task_command_settings_are_config_errors(task, override, message, tmp_path, capsys):
    """The tasks' commands check their files and settings when the env is built; train reports them
    in one line, like the core settings, and writes no log folder."""
    assert train_main([f"task={task}", *BASE[1:], f"log_root={tmp_path}", override]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {message}") and len(err.splitlines()) == 1, err
    assert not list(tmp_path.iterdir())


def test_a_term_whose_params_do_not_fit_its_function_is_a_config_error():
    """A task author's misspelt or missing term parameter is named at the config check, not raised as a
    TypeError from inside the first step."""
    import dataclasses

    from legged_lab.envs.cfg import EventTermCfg, RewardTermCfg
    from legged_lab.mdp import events, rewards

    def scaled_height(env, scale):
        return env.base_pos_w[:, 2] * scale

    cfg = registry.get("velocity-go1").env_cfg()

    def with_rewards(**terms):
        return dataclasses.replace(cfg, rewards={**cfg.rewards, **terms})

    misspelt = RewardTermCfg(rewards.track_lin_vel_xy_exp, weight=1.0, params={"stdd": 0.5})
    assert config_error(with_rewards(track_lin_vel_xy=misspelt)) == (
        "env.rewards.track_lin_vel_xy.params: 'stdd' is not a parameter of legged_lab.mdp.rewards.track_lin_vel_xy_exp; "
        "it takes ['std'] after env")
    missing = RewardTermCfg(scaled_height, weight=1.0)
    assert config_error(with_rewards(height=missing)).endswith("scaled_height needs 'scale', which is not set")
    assert config_error(with_rewards(height=dataclasses.replace(missing, params={"scale": 2.0}))) is None
    event = EventTermCfg(events.randomize_ground_friction, mode="startup", params={"friction": (0.5, 1.0)})
    assert config_error(dataclasses.replace(cfg, events={"friction": event})) == (
        "env.events.friction.params: 'friction' is not a parameter of legged_lab.mdp.events.randomize_ground_friction; "
        "it takes ['friction_range'] after env, mask")
    assert config_error(with_rewards(x=RewardTermCfg(None, weight=1.0))) == "env.rewards.x.func: expected a function, got None"
