"""Pinocchio and CasADi kinematics agree with the corrected MuJoCo model."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from legged_lab.sim.scene import default_qpos, joint_indices
from tools.trajopt.model import load


@pytest.mark.parametrize("name", ["mini_cheetah", "go1"])
def test_mass_and_feet_match_mujoco(name, cheetah):
    model = cheetah if name == "mini_cheetah" else load(name)
    m = model.mj_model
    base = m.body(model.robot.base_body).id
    assert model.mass == pytest.approx(m.body_subtreemass[base], rel=1e-9)
    if name == "mini_cheetah":
        assert model.mass == pytest.approx(9.0, abs=1e-6)  # the spec_edit correction reached Pinocchio

    rng = np.random.default_rng(0)
    qadr, _ = joint_indices(m, model.robot.joint_names)
    for trial in range(3):
        q = model.q_default if trial == 0 else rng.uniform(model.q_lower, model.q_upper)
        d = mujoco.MjData(m)
        d.qpos[:] = default_qpos(m, model.robot, base_pos=(0.0, 0.0, 0.0))
        d.qpos[qadr] = q
        mujoco.mj_forward(m, d)
        feet_mj = []
        for fb in model.robot.foot_bodies:
            bid = m.body(fb).id
            g = min((g for g in range(m.ngeom) if m.geom_bodyid[g] == bid and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE),
                    key=lambda g: m.geom_pos[g][2])
            feet_mj.append(d.geom_xpos[g])
        feet_mj = np.array(feet_mj).T
        data = model.pin_model.createData()
        pin.framesForwardKinematics(model.pin_model, data, model.pin_q(q))
        feet_pin = np.array([data.oMf[f].translation for f in model.foot_frame_ids]).T
        np.testing.assert_allclose(feet_pin, feet_mj, atol=1e-9)
        np.testing.assert_allclose(np.array(model.feet_fn(q)), feet_mj, atol=1e-9)
        np.testing.assert_allclose(np.array(model.com_fn(q)).ravel(), d.subtree_com[base], atol=1e-9)
        # leg Jacobian against MuJoCo's
        jac = np.array(model.leg_jac_fn(q))
        jp = np.zeros((3, m.nv))
        _, vadr = joint_indices(m, model.robot.joint_names)
        for leg, fb in enumerate(model.robot.foot_bodies):
            mujoco.mj_jac(m, d, jp, None, feet_mj[:, leg], m.body(fb).id)
            np.testing.assert_allclose(jac[:, 3 * leg: 3 * leg + 3], jp[:, vadr[3 * leg: 3 * leg + 3]], atol=1e-9)
