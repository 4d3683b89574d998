"""The heuristic initial guess meets the start and landing conditions of the transcription."""

import numpy as np
import pytest

from tools.trajopt.command import LANDING_TOL, JumpCommand
from tools.trajopt.heuristic import initialize, rot_rpy
from tools.trajopt.problem import LANDING_SLACK
from tools.trajopt.schedule import Schedule


@pytest.mark.parametrize("cmd", [JumpCommand(0.35, 0.0, 0.05, 0.75, 0.0), JumpCommand(0.4, 0.25, 0.08, 0.88, -0.25),
                                 JumpCommand(0.33, -0.2, 0.0, 0.4, 0.2)])
@pytest.mark.parametrize("rear_last", [True, False])
def test_guess_meets_start_and_landing(cheetah, cmd, rear_last):
    sched = Schedule(rear_last=rear_last)
    h = initialize(cheetah, cmd, sched)
    g, r = h.guess, cheetah.foot_radius
    n = len(g.dt)
    assert g.c.shape == (3, n + 1) and g.f.shape == (12, n)
    # start: at rest, level, commanded heading, default joints, feet on the ground, CoM over the origin
    np.testing.assert_allclose(g.c[:, 0], h.c_start, atol=1e-12)
    np.testing.assert_allclose(h.c_start[:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(g.v[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(g.L[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(g.rpy[:, 0], [0, 0, cmd.yaw], atol=1e-12)
    np.testing.assert_allclose(g.q[:, 0], cheetah.q_default, atol=1e-12)
    np.testing.assert_allclose(g.p.reshape(4, 3, -1)[:, 2, 0], r, atol=1e-9)
    # landing: at rest, level, final heading, CoM in the (shrunk) landing square, feet on the ground
    np.testing.assert_allclose(g.v[:, n], 0.0, atol=1e-12)
    np.testing.assert_allclose(g.L[:, n], 0.0, atol=1e-12)
    np.testing.assert_allclose(g.rpy[:, n], [0, 0, cmd.final_yaw], atol=1e-12)
    target = np.array(cmd.landing_target())
    assert np.all(np.abs(g.c[:2, n] - target) <= LANDING_SLACK * LANDING_TOL)
    np.testing.assert_allclose(g.q[:, n], cheetah.q_default, atol=1e-12)
    np.testing.assert_allclose(g.p.reshape(4, 3, -1)[:, 2, n], r, atol=1e-9)
    # the landing footprint is past the obstacle
    if cmd.has_obstacle:
        assert g.p.reshape(4, 3, -1)[:, 0, n].min() > cmd.obstacle_far + r
    # kinematic consistency of the guess at every node
    base = g.base_pos(cheetah)
    for k in range(n + 1):
        feet = base[:, k:k + 1] + rot_rpy(g.rpy[:, k]) @ np.array(cheetah.feet_fn(g.q[:, k]))
        np.testing.assert_allclose(g.p[:, k], feet.T.ravel(), atol=1e-9)
    # joints inside the planning box
    assert np.all(g.q >= cheetah.q_lower[:, None] - 1e-12) and np.all(g.q <= cheetah.q_upper[:, None] + 1e-12)


def test_command_validation():
    with pytest.raises(ValueError, match="height"):
        JumpCommand(height=0.5).validate()
    with pytest.raises(ValueError, match="hind feet"):
        JumpCommand(distance=0.35, height=0.05, jump=0.5).validate()
