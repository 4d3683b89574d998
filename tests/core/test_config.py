import pytest

from legged_lab.config import ConfigError, apply_overrides, parse_overrides
from legged_lab.runner import load_run_cfg


def test_parse_typed_values():
    assert parse_overrides(["a=1", "b=1.5", "c=true", "d=[1, 2]", "e=null", "f=logs/x.pt"]) == [
        ("a", 1), ("b", 1.5), ("c", True), ("d", [1, 2]), ("e", None), ("f", "logs/x.pt")]


def test_good_overrides_reach_nested_fields():
    cfg = load_run_cfg(["task=velocity-go1", "env.num_envs=64", "agent.max_iterations=2", "device=cpu", "seed=1",
                        "env.rewards.track_lin_vel_xy.weight=2", "robot.kp={'.*': 30.0}",
                        "env.commands.lin_vel_x=[-0.5, 0.5]", "agent.algorithm.learning_rate=3e-4"])
    assert cfg.env.num_envs == 64 and cfg.agent.max_iterations == 2 and cfg.device == "cpu" and cfg.seed == 1
    assert cfg.env.rewards["track_lin_vel_xy"].weight == 2.0
    assert isinstance(cfg.env.rewards["track_lin_vel_xy"].weight, float)
    assert cfg.env.robot.kp == {".*": 30.0}
    assert cfg.env.commands.lin_vel_x == (-0.5, 0.5)
    assert cfg.agent.algorithm.learning_rate == pytest.approx(3e-4)


@pytest.mark.parametrize("arg, message", [
    ("env.num_env=3", "unknown key 'num_env' in env; valid: ["),
    ("env.rewards.nope.weight=1", "unknown key 'nope' in env.rewards; valid: ["),
    ("env.num_envs=abc", "env.num_envs: expected int, got 'abc'"),
    ("env.num_envs=1.5", "env.num_envs: expected int"),
    ("agent.max_iterations=true", "agent.max_iterations: expected int"),
    ("env.commands.lin_vel_x=[1]", "expected 2 values"),
    ("env.scene=1", "is a group of settings"),
    ("env.rewards.track_lin_vel_xy.func=x", "a function cannot be set"),
    ("seed", "expected key=value"),
    ("env.capture_mode=one", "env.capture_mode: expected 'whole' or 'split', got 'one'"),
    ("env.actuator.type=servo", "env.actuator.type: expected 'ideal_pd' or 'dc_motor', got 'servo'"),
])
def test_bad_overrides_name_key_and_choices(arg, message):
    with pytest.raises(ConfigError, match=None) as info:
        load_run_cfg(["task=velocity-go1", arg])
    assert message in str(info.value)


def test_unknown_task_lists_tasks():
    with pytest.raises(ConfigError) as info:
        load_run_cfg(["task=nope"])
    assert "velocity-go1" in str(info.value)


def test_missing_task():
    with pytest.raises(ConfigError, match="task: missing"):
        load_run_cfg(["env.num_envs=2"])


def test_apply_overrides_on_plain_dataclass():
    from dataclasses import dataclass

    @dataclass
    class C:
        x: float = 0.0
        y: str | None = None

    c = C()
    apply_overrides(c, [("x", 2), ("y", "a")])
    assert c.x == 2.0 and c.y == "a"
    with pytest.raises(ConfigError, match="valid: \\['x', 'y'\\]"):
        apply_overrides(c, [("z", 1)])


def test_term_params_keep_the_type_of_their_default():
    """A term's params are a plain dict; an override takes the shape of the value it replaces."""
    cfg = load_run_cfg(["task=latent-style-go1", "env.events.push.params.velocity_range=[-1, 1]",
                        "env.events.reset_base.params.yaw_range=1"])
    assert cfg.env.events["push"].params["velocity_range"] == (-1.0, 1.0)
    assert all(isinstance(v, float) for v in cfg.env.events["push"].params["velocity_range"])
    assert cfg.env.events["reset_base"].params["yaw_range"] == 1.0
    with pytest.raises(ConfigError, match=r"velocity_range: expected 2 values"):
        load_run_cfg(["task=latent-style-go1", "env.events.push.params.velocity_range=[1, 2, 3]"])
    with pytest.raises(ConfigError, match=r"params.velocity_range: expected \[low, high\]"):
        load_run_cfg(["task=latent-style-go1", "env.events.push.params.velocity_range=[0.5, -0.5]"])
    with pytest.raises(ConfigError, match=r"env.events.push.mode: expected 'startup', 'reset' or 'interval'"):
        load_run_cfg(["task=latent-style-go1", "env.events.push.mode=sometimes"])
