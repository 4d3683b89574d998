"""Whole-body inverse-dynamics QP (Pinocchio): the model agrees with MuJoCo's, the QP balances a
standing robot within the torque limits, and it keeps mini_cheetah's pace up."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from legged_lab.robots import get_robot
from legged_lab.sim.scene import build_model, default_qpos, joint_indices
from tools.reference.commands import ROBOT_RANGES, CommandSchedule
from tools.reference.controller import ControllerCfg
from tools.reference.gait import get_gait
from tools.reference.rollout import Rollout, RolloutCfg, baseline_report
from tools.reference.srbd import GRAVITY
from tools.reference.wbid import InverseDynamicsQP, mujoco_to_pinocchio, pinocchio_model


@pytest.mark.parametrize("name", ["go1", "mini_cheetah"])
def test_pinocchio_dynamics_match_mujoco(name):
    """Forward dynamics of both models from one random state (airborne, frictionloss off: no
    constraint forces) give the same joint accelerations. mini_cheetah's MJCF lists its legs in
    another order than the robot's joints, which the joint map handles."""
    robot = get_robot(name)
    m = build_model(robot)
    m.dof_frictionloss[:] = 0.0
    d = mujoco.MjData(m)
    qa, va = joint_indices(m, robot.joint_names)
    rng = np.random.default_rng(1)
    d.qpos[:] = default_qpos(m, robot)
    d.qpos[2] = 1.0
    d.qpos[3:7] = np.array([0.98, 0.1, 0.1, 0.1]) / np.linalg.norm([0.98, 0.1, 0.1, 0.1])
    d.qpos[qa] += rng.normal(0, 0.2, 12)
    d.qvel[:] = rng.normal(0, 1, m.nv)
    tau = rng.normal(0, 3, 12)
    d.ctrl[:] = tau
    mujoco.mj_forward(m, d)
    assert d.ncon == 0 and d.nefc == 0
    model, frames, joint_map = pinocchio_model(robot)
    data = model.createData()
    q, v = mujoco_to_pinocchio(np.r_[d.qpos[:7], d.qpos[qa]], np.r_[d.qvel[:6], d.qvel[va]], joint_map)
    t = np.zeros(model.nv)
    t[6 + joint_map] = tau + d.qfrc_passive[va]
    a = pin.aba(model, data, q, v, t)
    # Measured: 2e-13 (go1), 5e-5 (mini_cheetah) rad/s^2 on accelerations of ~400 rad/s^2.
    np.testing.assert_allclose(a[6 + joint_map], d.qacc[va], atol=1e-3)
    pin.framesForwardKinematics(model, data, q)
    for i, body in enumerate(robot.foot_bodies):
        b = m.body(body).id
        g = [g for g in range(m.ngeom) if m.geom_bodyid[g] == b and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE][0]
        np.testing.assert_allclose(data.oMf[frames[i]].translation, d.geom_xpos[g], atol=1e-9)


def test_standing_qp_balances_the_weight_within_limits():
    robot = get_robot("go1")
    m = build_model(robot)
    d = mujoco.MjData(m)
    d.qpos[:] = default_qpos(m, robot)
    mujoco.mj_forward(m, d)
    qa, va = joint_indices(m, robot.joint_names)
    mass = float(sum(m.body_mass))
    limit = np.asarray(robot.per_joint(robot.torque_limit, "torque_limit"))
    qp = InverseDynamicsQP(robot, 0.6, 2.0, 1.5 * mass * GRAVITY, limit)
    feet = np.array([d.geom_xpos[[g for g in range(m.ngeom) if m.geom_bodyid[g] == m.body(b).id
                                  and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE][0]] for b in robot.foot_bodies])
    com = d.subtree_com[m.body(robot.base_body).id]
    # The plan: vertical forces with the weight's sum and no moment about the COM (min-norm).
    r = feet - com
    fz = np.linalg.lstsq(np.stack([np.ones(4), r[:, 1], r[:, 0]]), [mass * GRAVITY, 0.0, 0.0], rcond=None)[0]
    plan = np.zeros((4, 3))
    plan[:, 2] = fz
    out = qp.compute(np.r_[d.qpos[:7], d.qpos[qa]], np.r_[d.qvel[:6], d.qvel[va]], np.ones(4, bool), plan, r,
                     feet, np.zeros((4, 3)), np.zeros(12))
    assert out is not None and qp.last_status == "solved"
    tau, f = out
    assert f[:, 2].sum() == pytest.approx(mass * GRAVITY, rel=0.01)
    assert np.all(np.abs(f[:, :2]) <= 0.6 * f[:, 2:3] + 1e-3)
    assert np.all(np.abs(tau) <= limit + 1e-9)
    # Standing still: almost no acceleration of the base, the stance feet fixed.
    assert np.abs(qp.last_qdd[:6]).max() < 0.05
    # The torques hold the robot: replaying them for 0.2 s in MuJoCo keeps the trunk within 2 cm.
    z0 = d.qpos[2]
    d.ctrl[:] = tau
    for _ in range(100):
        mujoco.mj_step(m, d)
    assert abs(d.qpos[2] - z0) < 0.02


def test_inverse_dynamics_keeps_mini_cheetah_pace_up():
    """The force allocation alone let mini_cheetah's pace roll over every few seconds (6 falls in
    20 s); with the inverse-dynamics QP it stays up (measured: 0 falls in the 20 s sweep)."""
    robot = get_robot("mini_cheetah")
    cfg = ControllerCfg()
    cfg.wbc.mode = "id"
    rollout = Rollout(robot, get_gait("pace"), cfg, RolloutCfg(duration=4.0))
    log = rollout.run(CommandSchedule(ROBOT_RANGES["mini_cheetah"], 4.0, fixed=(0.5, 0.0, 0.0)))
    rep = baseline_report(log)
    assert rep["falls"] == 0
    assert rollout.ctrl.wbid_used > 0.95 * len(log["time"])
    late = log["time"] >= 2.0
    assert abs(log["base_lin_vel_b"][late, 0].mean() - 0.5) < 0.1
    assert np.abs(log["base_rpy"][late, :2]).max() < 0.3
