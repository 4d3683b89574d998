"""Convex MPC QP and gait schedules."""

import numpy as np
import pytest

from legged_lab.robots import get_robot
from legged_lab.sim.scene import build_model, default_qpos
from tools.reference.gait import get_gait
from tools.reference.mpc import ConvexMPC, MPCCfg, reference_trajectory
from tools.reference.srbd import GRAVITY, composite_rigid_body, rot_z


@pytest.fixture(scope="module")
def body():
    robot = get_robot("go1")
    model = build_model(robot)
    return composite_rigid_body(model, default_qpos(model, robot), robot.base_body)


FEET = np.array([[0.19, -0.13, -0.27], [0.19, 0.13, -0.27], [-0.19, -0.13, -0.27], [-0.19, 0.13, -0.27]])


def standing_state(height=0.27):
    x0 = np.zeros(13)
    x0[5] = height
    x0[12] = -GRAVITY
    return x0


def check_cones(forces, contact, cfg):
    fz_max = cfg.fz_max_factor * 12.743448 * GRAVITY
    tol = 1e-3
    for k in range(forces.shape[0]):
        for leg in range(4):
            fx, fy, fz = forces[k, leg]
            if contact[k, leg]:
                assert cfg.fz_min - tol <= fz <= fz_max + tol
                assert abs(fx) <= cfg.mu * fz + tol and abs(fy) <= cfg.mu * fz + tol
            else:
                assert np.abs(forces[k, leg]).max() < tol


def test_rigid_body_is_the_whole_robot(body):
    assert body.mass == pytest.approx(12.743448, rel=1e-6)  # go1.xml total
    assert np.all(np.linalg.eigvalsh(body.inertia_body) > 0)


def test_standing_forces_sum_to_weight(body):
    cfg = MPCCfg()
    mpc = ConvexMPC(body, cfg)
    x0 = standing_state()
    ref = reference_trajectory(x0, np.zeros(3), 0.27, cfg.horizon, cfg.dt)
    contact = np.ones((cfg.horizon, 4), dtype=bool)
    f = mpc.solve(x0, ref, contact, np.eye(3), FEET)
    assert mpc.last_status == "solved"
    total = f.sum(axis=1)  # (horizon, 3)
    weight = body.mass * GRAVITY
    assert np.all(np.abs(total[:, 2] - weight) < 0.01 * weight)
    assert np.all(np.abs(total[:, :2]) < 0.01 * weight)
    # Symmetric stance: each foot carries about a quarter.
    assert np.allclose(f[0, :, 2], weight / 4, rtol=0.05)
    check_cones(f, contact, cfg)


def test_cones_and_bounds_hold_while_moving(body):
    cfg = MPCCfg()
    mpc = ConvexMPC(body, cfg)
    gait = get_gait("trot")
    rng = np.random.default_rng(0)
    for step in range(20):
        x0 = standing_state()
        x0[0:3] = rng.normal(0, 0.05, 3)
        x0[6:9] = rng.normal(0, 0.3, 3)
        x0[9:12] = [0.8, 0.2, 0.0]
        rot = rot_z(x0[2])
        command = np.array([1.0, 0.3, 0.8])  # demands forward, lateral and yaw acceleration
        ref = reference_trajectory(x0, command, 0.27, cfg.horizon, cfg.dt)
        contact = gait.horizon(step * 0.013, cfg.dt, cfg.horizon)
        f = mpc.solve(x0, ref, contact, rot, FEET + rng.normal(0, 0.02, FEET.shape))
        assert mpc.last_status == "solved"
        check_cones(f, contact, cfg)
        # The plan pushes in the commanded directions where the cone allows.
    assert f[:, :, 0].sum() > 0


def test_gait_schedules():
    t = np.linspace(0, 2, 401)
    trot = np.array([get_gait("trot").contact(x) for x in t])
    pace = np.array([get_gait("pace").contact(x) for x in t])
    bound = np.array([get_gait("bound").contact(x) for x in t])
    FR, FL, RR, RL = range(4)
    # Trot: diagonal pairs in phase, the two pairs out of phase.
    assert np.array_equal(trot[:, FR], trot[:, RL]) and np.array_equal(trot[:, FL], trot[:, RR])
    assert not np.array_equal(trot[:, FR], trot[:, FL])
    # Pace: lateral pairs.
    assert np.array_equal(pace[:, FR], pace[:, RR]) and np.array_equal(pace[:, FL], pace[:, RL])
    assert not np.array_equal(pace[:, FR], pace[:, FL])
    # Bound: front pair, rear pair.
    assert np.array_equal(bound[:, FR], bound[:, FL]) and np.array_equal(bound[:, RR], bound[:, RL])
    assert not np.array_equal(bound[:, FR], bound[:, RR])
    for name, c in (("trot", trot), ("pace", pace), ("bound", bound)):
        g = get_gait(name)
        assert c.mean() == pytest.approx(g.duty, abs=0.02)  # duty factor
        assert c.any(axis=1).all()  # at least one foot down (duty >= 0.5)
    stand = get_gait("stand")
    assert all(stand.contact(x).all() for x in t)
    g = get_gait("trot")
    assert g.phase(0.0) == 0.0 and g.phase(g.period * 1.25) == pytest.approx(0.25)
    s = g.swing_progress(g.period * (g.duty + 0.5 * (1 - g.duty)))
    assert s[0] == pytest.approx(0.5) and s[1] == 0.0


def test_unknown_gait():
    with pytest.raises(ValueError, match="gait"):
        get_gait("gallop_typo")
