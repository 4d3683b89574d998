"""legged_lab.sim2sim: an exported policy run in plain MuJoCo, its observations and its errors."""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import onnx
import pytest
import torch

from legged_lab.io.policy_export import read_policy_metadata
from legged_lab.sim2sim import ObservationBuilder, Sim2Sim, _fallen, main, read_state

REPORT_KEYS = {"lin_vel_rms_error_mps", "yaw_rate_rms_error_radps", "falls", "falls_per_min", "torque_rms_Nm",
               "commands", "physics_dt_s", "control_dt_s", "robot", "tracked_steps", "torque_limit_from"}


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """A fresh velocity-go1 runner's export, and its env (noise off, so observations compare exactly)."""
    from legged_lab.runner import Runner, load_run_cfg, make_env

    tmp = tmp_path_factory.mktemp("sim2sim")
    torch.manual_seed(0)
    cfg = load_run_cfg(["task=velocity-go1", "device=cpu", "env.num_envs=2", "seed=0",
                        "env.observations.policy.noise=false"])
    env = make_env(cfg)
    Runner(env, cfg.agent, str(tmp), "cpu", cfg.task).save(str(tmp / "model_0.pt"))
    return tmp / "policy.onnx", env


def _with_metadata(src, dst, edit):
    """Copy the ONNX file ``src`` to ``dst`` with ``edit(props)`` applied to its metadata dict."""
    model = onnx.load(str(src))
    props = {p.key: p.value for p in model.metadata_props}
    edit(props)
    del model.metadata_props[:]
    for key, value in props.items():
        model.metadata_props.add(key=key, value=value)
    onnx.save(model, str(dst))
    return dst


def test_a_fresh_export_runs_and_reports_finite_figures(exported, tmp_path):
    path, _ = exported
    out = tmp_path / "result.json"
    assert main([str(path), "duration_s=2", "pushes=1", "push_mps=0.3", "seed=3", f"out={out}"]) == 0
    report = json.loads(out.read_text())
    assert REPORT_KEYS <= set(report)
    assert report["robot"] == "go1" and report["physics_dt_s"] == 0.001 and report["torque_limit_from"] == "actuator"
    assert report["control_dt_s"] == pytest.approx(0.02)
    for key in ("torque_rms_Nm", "falls_per_min"):
        assert math.isfinite(report[key]) and report[key] >= 0.0
    for key in ("lin_vel_rms_error_mps", "yaw_rate_rms_error_radps"):
        assert report[key] is None or math.isfinite(report[key])
    assert report["torque_rms_Nm"] > 0.0
    ranges = np.array(next(c["range"] for c in read_policy_metadata(path)["commands"]))
    for entry in report["commands"]:
        assert len(entry["command"]) == 3
        assert np.all(ranges[:, 0] <= entry["command"]) and np.all(entry["command"] <= ranges[:, 1])
    # The existing result is kept unless overwrite=1.
    assert main([str(path), "duration_s=0.1", f"out={out}"]) == 2
    assert json.loads(out.read_text()) == report


def test_observations_of_the_default_pose_at_rest(exported):
    path, _ = exported
    sim = Sim2Sim(str(path))
    sim.reset()
    s = sim.state()
    np.testing.assert_allclose(s.projected_gravity_b, [0.0, 0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(s.base_lin_vel_b, 0.0, atol=1e-12)
    np.testing.assert_allclose(s.base_ang_vel_b, 0.0, atol=1e-12)
    md = dict(sim.metadata, observation=[{"name": "joint_pos_rel", "dim": 12, "scale": 1.0},
                                         {"name": "gait_phase", "dim": 2, "scale": 1.0, "params": {"period_s": 0.4}},
                                         {"name": "base_height", "dim": 1, "scale": 2.0}])
    obs = ObservationBuilder(md, "test")(s, np.zeros(3), np.zeros(12), t_episode_s=0.1)
    np.testing.assert_allclose(obs[:12], 0.0, atol=1e-6)
    np.testing.assert_allclose(obs[12:14], [math.cos(0.5 * math.pi), math.sin(0.5 * math.pi)], atol=1e-6)
    assert obs[14] == pytest.approx(2.0 * sim.robot.init_base_height)


def test_the_fall_rule(exported):
    """Standing is no fall; tilted past 1 rad, or with the base on the ground, is."""
    path, _ = exported
    sim = Sim2Sim(str(path))
    h0 = sim.robot.init_base_height

    def fallen(quat=(1.0, 0.0, 0.0, 0.0), height=h0):
        sim.reset()
        sim.data.qpos[sim.base_qpos + 2] = height
        sim.data.qpos[sim.base_qpos + 3 : sim.base_qpos + 7] = quat
        mujoco.mj_forward(sim.model, sim.data)
        return _fallen(sim.model, sim.data, sim.state(), h0, sim.allowed, sim.ground)

    assert not fallen()
    assert fallen(quat=(math.cos(0.55), math.sin(0.55), 0.0, 0.0))  # roll 1.1 rad
    assert not fallen(quat=(math.cos(0.45), 0.0, math.sin(0.45), 0.0))  # pitch 0.9 rad: under the limit
    assert fallen(height=0.4 * h0)


def test_the_torque_law_follows_the_exported_actuator_line(exported):
    """A fresh export carries the DC-motor entry; at speed the torque stops on its line."""
    path, _ = exported
    law = Sim2Sim(str(path)).torque
    assert law.stall is not None and np.all(np.isfinite(law.no_load))
    n = len(law.kp)
    qd = 0.5 * law.no_load
    tau = law(np.full(n, 10.0), np.zeros(n), -qd)
    expected = np.minimum(law.limit, np.maximum(0.0, law.stall * (1.0 - np.abs(qd) / law.no_load)))
    np.testing.assert_allclose(tau, expected)
    np.testing.assert_allclose(law(np.full(n, 1e-3), np.zeros(n), np.zeros(n)), law.kp * 1e-3)


def test_observations_match_the_training_env(exported):
    """The builder on the env's own MuJoCo state gives the env's policy observation."""
    path, env = exported
    sim = Sim2Sim(str(path))
    torch.manual_seed(1)
    env.reset()
    for _ in range(5):
        actions = 0.5 * torch.randn(env.num_envs, 12)
        obs, *_ = env.step(actions)
    data = mujoco.MjData(sim.model)
    data.qpos[:] = env.sim.qpos[0].numpy()
    data.qvel[:] = env.sim.qvel[0].numpy()
    s = read_state(data, sim.base_qpos, sim.base_qvel, sim.jq, sim.jv)
    ours = sim.observe(s, env.command.command[0].numpy(), env.actions[0].numpy(), 0.0)
    np.testing.assert_allclose(ours, obs["policy"][0].numpy(), atol=1e-4)


def test_bad_input_is_named(exported, tmp_path, capsys):
    path, _ = exported
    missing = tmp_path / "nowhere.onnx"
    assert main([str(missing)]) == 2
    assert str(missing) in capsys.readouterr().err

    no_joints = _with_metadata(path, tmp_path / "no_joints.onnx", lambda p: p.pop("joint_names"))
    assert main([str(no_joints), "duration_s=0.1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and str(no_joints) in err and "joint_names" in err

    def unknown_term(props):
        terms = json.loads(props["observation"])
        terms[0]["name"] = "foot_clearance"
        props["observation"] = json.dumps(terms)

    unknown = _with_metadata(path, tmp_path / "unknown.onnx", unknown_term)
    assert main([str(unknown), "duration_s=0.1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and str(unknown) in err and "foot_clearance" in err

    short = _with_metadata(path, tmp_path / "short.onnx", lambda p: p.update(
        observation=json.dumps(json.loads(p["observation"])[:-1])))
    assert main([str(short), "duration_s=0.1"]) == 2
    err = capsys.readouterr().err
    assert str(short) in err and "observation" in err and "obs_dim" in err

    assert main([str(path), "robot=nobot", "duration_s=0.1"]) == 2
    assert "robot" in capsys.readouterr().err
    assert main([str(path), "pushes=-1"]) == 2
    assert "pushes" in capsys.readouterr().err
