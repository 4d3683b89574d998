"""Closed loop in MuJoCo: go1 trots at 0.3 m/s without falling and tracks the command."""

import numpy as np

from legged_lab.robots import get_robot
from tools.reference.commands import ROBOT_RANGES, CommandSchedule
from tools.reference.gait import get_gait
from tools.reference.rollout import Rollout, RolloutCfg, baseline_report


def test_go1_trot_tracks_velocity():
    robot = get_robot("go1")
    rollout = Rollout(robot, get_gait("trot"), cfg=RolloutCfg(duration=3.0))
    log = rollout.run(CommandSchedule(ROBOT_RANGES["go1"], 3.0, fixed=(0.3, 0.0, 0.0)))
    rep = baseline_report(log)
    assert rep["falls"] == 0
    late = log["time"] >= 1.5
    v = log["base_lin_vel_b"][late]
    # Measured (MuJoCo 4.0.0): mean vx 0.31 m/s, vx RMS error 0.03 m/s after the first 0.5 s.
    # Tolerances: mean within 0.05 m/s of the command, RMS error (trot's within-cycle surge
    # included) under 0.10 m/s, lateral drift under 0.05 m/s, level body within 0.1 rad.
    assert abs(v[:, 0].mean() - 0.3) < 0.05
    assert rep["vx_rms_error"] < 0.10
    assert abs(v[:, 1].mean()) < 0.05
    assert np.abs(log["base_rpy"][late, :2]).max() < 0.1
    assert rep["torque_peak"] <= 35.55 + 1e-9
    # Scheduled stance feet are on the ground (measured 0.84; the misses are touchdowns up to
    # 30 ms late, at the start of stance).
    plan, touch = log["contact_plan"][late], log["foot_contact"][late]
    assert (plan & touch).sum() / plan.sum() > 0.75


def test_baseline_report_counts_falls_and_skips_settling():
    n = 200
    log = {
        "time": np.arange(n) * 0.01,
        "episode": np.repeat([0, 1], [120, 80]),
        "base_lin_vel_b": np.zeros((n, 3)),
        "base_ang_vel_b": np.zeros((n, 3)),
        "command": np.zeros((n, 3)),
        "joint_torque": np.full((n, 12), 2.0),
    }
    log["command"][:, 0] = 0.5
    log["base_lin_vel_b"][:, 0] = 0.5
    log["base_lin_vel_b"][120:170, 0] = -3.0  # the first 0.5 s after the reset: excluded
    log["base_lin_vel_b"][:50, 0] = -3.0  # the first 0.5 s of the run: excluded
    rep = baseline_report(log, settle=0.5, torque_limit=np.full(12, 2.0))
    assert rep["falls"] == 1
    assert rep["vx_rms_error"] == 0.0
    assert rep["torque_rms"] == 2.0 and rep["torque_peak"] == 2.0
    assert rep["torque_saturation_fraction"] == 1.0
