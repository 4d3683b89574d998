"""robot.calibration=calibrated.yaml changes the model and the actuator that training runs."""

import math

import numpy as np
import pytest
import torch

from legged_lab.calibration import CalibrationError, load_calibration, write_calibration
from legged_lab.config import ConfigError
from legged_lab.runner import load_run_cfg, make_env
from legged_lab.train import main as train_main

EFFECTS = [
    {"type": "coulomb_friction", "joints": ["FR_calf_joint"], "params": {"FR_calf_joint": 0.9}},
    {"type": "viscous_damping", "joints": ["FL_calf_joint"], "params": {"FL_calf_joint": 0.6}},
    {"type": "armature", "joints": ["RR_calf_joint"], "params": {"RR_calf_joint": 0.03}},
    {"type": "backlash", "joints": ["RL_thigh_joint"], "params": {"RL_thigh_joint": 0.03}},
    {"type": "encoder_offset", "joints": ["FL_calf_joint"], "params": {"FL_calf_joint": 0.04}},
    {"type": "motor_strength", "joints": ["FL_thigh_joint"], "params": {"FL_thigh_joint": 0.8}},
    {"type": "torque_speed_limit", "joints": ["FR_calf_joint"],
     "params": {"FR_calf_joint": {"stall_torque": 23.7, "no_load_speed": 15.0}}},
    {"type": "actuator_latency", "joints": [], "params": {"latency": 0.008}},
    {"type": "pd_gain_scale", "joints": [], "params": {"kp": 0.8, "kd": 1.2}},
    {"type": "payload", "joints": [], "params": {"mass": 1.5, "com": [0.05, 0.0, 0.02]}},
    {"type": "foot_friction", "joints": [], "params": {"mu": 0.35}},
]


def test_calibrated_config_reaches_model_and_actuator(tmp_path):
    path = tmp_path / "calibrated.yaml"
    write_calibration(path, "go1", EFFECTS)
    nominal = make_env(load_run_cfg(["task=velocity-go1", "device=cpu", "env.num_envs=2"]))
    env = make_env(load_run_cfg(["task=velocity-go1", "device=cpu", "env.num_envs=2", f"robot.calibration={path}"]))
    m, m0 = env.mj_model, nominal.mj_model
    dof = lambda model, name: model.jnt_dofadr[model.joint(name).id]
    assert math.isclose(m.dof_frictionloss[dof(m, "FR_calf_joint")], 0.9)
    assert math.isclose(m.dof_damping[dof(m, "FL_calf_joint")], 0.6)
    assert math.isclose(m.dof_armature[dof(m, "RR_calf_joint")], 0.03)
    assert math.isclose(m.dof_frictionloss[dof(m, "FL_calf_joint")], m0.dof_frictionloss[dof(m0, "FL_calf_joint")])
    trunk = m.body("trunk").id
    assert math.isclose(m.body_mass[trunk], m0.body_mass[trunk] + 1.5, rel_tol=1e-6)
    assert math.isclose(m.geom_friction[m.geom("FR").id][0], 0.35)
    p, names = env.actuator.params, env.joint_names
    j = names.index
    assert p["backlash"][0, j("RL_thigh_joint")].item() == pytest.approx(0.03)
    assert p["backlash"][0, j("FR_calf_joint")].item() == 0.0
    assert p["encoder_offset"][0, j("FL_calf_joint")].item() == pytest.approx(0.04)
    assert p["motor_strength"][0, j("FL_thigh_joint")].item() == pytest.approx(0.8)
    assert p["no_load_speed"][0, j("FR_calf_joint")].item() == pytest.approx(15.0)
    assert p["kp_scale"][0, 0].item() == pytest.approx(0.8) and p["kd_scale"][0, 0].item() == pytest.approx(1.2)
    # 8 ms at the 4 ms physics step of velocity-go1: two steps, every joint
    assert torch.equal(env.actuator.delay.channel_delay, torch.full((2, 60), 2))
    for _ in range(5):
        obs, reward, _, _ = env.step(torch.zeros(2, env.num_actions))
    assert torch.isfinite(obs["policy"]).all() and torch.isfinite(reward).all()
    assert not np.allclose(env.sim.qpos.numpy(), nominal.sim.qpos.numpy())


def test_train_runs_on_a_calibrated_config(tmp_path):
    path = tmp_path / "calibrated.yaml"
    write_calibration(path, "go1", EFFECTS[:3])
    assert train_main(["task=velocity-go1", "device=cpu", "env.num_envs=2", "agent.max_iterations=1",
                       "agent.num_steps_per_env=2", f"log_root={tmp_path}", "eval_steps=0",
                       f"robot.calibration={path}"]) == 0


def test_calibration_for_another_robot_is_refused(tmp_path):
    path = tmp_path / "calibrated.yaml"
    write_calibration(path, "spot", [])
    with pytest.raises(ConfigError, match="robot.calibration: .*calibration is for 'spot', not 'go1'"):
        load_run_cfg(["task=velocity-go1", "device=cpu", "env.num_envs=2", f"robot.calibration={path}"])
    robot = load_run_cfg(["task=velocity-go1", "device=cpu"]).env.robot
    with pytest.raises(CalibrationError, match="calibration is for 'spot', not 'go1'"):  # where the env reads it
        load_calibration(path, robot)


def test_a_malformed_calibration_stops_train_before_any_log(tmp_path, capsys):
    path = tmp_path / "calibrated.yaml"
    path.write_text("format_version: \"1\"\nrobot: go1\neffects: [\n  - type: armature\n")
    assert train_main(["task=velocity-go1", "device=cpu", "env.num_envs=2", f"log_root={tmp_path / 'logs'}",
                       f"robot.calibration={path}"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: robot.calibration: ") and "not valid YAML at line" in err
    assert len(err.splitlines()) == 1 and not (tmp_path / "logs").exists()
