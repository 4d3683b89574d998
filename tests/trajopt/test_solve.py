"""The optimizer solves easy jumps; collision and friction constraints hold at the solution."""

import numpy as np

from tools.trajopt.heuristic import rot_rpy
from tools.trajopt.model import GRAVITY
from tools.trajopt.problem import FORCE_MAX_BODYWEIGHTS, MU, TAU_FRACTION

TOL = 1e-5


def test_easy_jump_solves(easy_plan, obstacle_plan):
    for plan in (easy_plan, obstacle_plan):
        assert plan.success, plan.status
        assert plan.max_violation < 1e-4
        t = plan.trajectory
        target = np.array(plan.command.landing_target())
        assert np.linalg.norm(t.c[:2, -1] - target) < 0.1
        assert np.all(np.abs(t.v[:, -1]) < 1e-6)
        assert t.c[2].max() > t.c[2, 0] + 0.03  # it actually jumps
        # a real flight phase: no force at all while no foot is in contact
        flight = ~t.contact[:-1].any(axis=1)
        assert flight.sum() >= 5 and np.abs(t.f[:, flight]).max() < 1e-6
        # start at rest in the default pose, commanded heading; landing level at the final heading
        np.testing.assert_allclose(t.v[:, 0], 0.0, atol=1e-6)
        np.testing.assert_allclose(t.rpy[:, 0], [0, 0, plan.command.yaw], atol=1e-6)
        np.testing.assert_allclose(t.rpy[:, -1], [0, 0, plan.command.final_yaw], atol=1e-6)


def test_limits_hold(easy_plan, obstacle_plan, cheetah):
    """Joint box, joint speeds, force bound and the stance legs' static torques at the solution."""
    m = cheetah
    for plan in (easy_plan, obstacle_plan):
        t = plan.trajectory
        assert np.all(t.q >= m.q_lower[:, None] - TOL) and np.all(t.q <= m.q_upper[:, None] + TOL)
        assert np.all(np.abs(t.qd) <= m.qd_limit[:, None] + TOL)
        f = t.f.reshape(4, 3, -1)
        assert f[:, 2].max() <= FORCE_MAX_BODYWEIGHTS * m.mass * GRAVITY + TOL
        for k in range(t.f.shape[1]):
            jac = np.array(m.leg_jac_fn(t.q[:, k]))
            rot = rot_rpy(t.rpy[:, k])
            for i in np.flatnonzero(t.contact[k]):
                tau = -jac[:, 3 * i: 3 * i + 3].T @ (rot.T @ f[i, :, k])
                assert np.all(np.abs(tau) <= TAU_FRACTION * m.tau_limit[3 * i: 3 * i + 3] + 1e-4), (k, i, tau)


def test_collision_and_friction_hold(obstacle_plan, cheetah):
    plan, model = obstacle_plan, cheetah
    t, cmd, r = plan.trajectory, plan.command, cheetah.foot_radius
    (x0, x1), _, (_, h) = cmd.obstacle_box()
    base = t.base_pos(model)
    crossed = False
    for k in range(t.c.shape[1]):
        rot = rot_rpy(t.rpy[:, k])
        feet = base[:, k:k + 1] + rot @ np.array(model.feet_fn(t.q[:, k]))
        np.testing.assert_allclose(t.p[:, k], feet.T.ravel(), atol=1e-4)
        knees = base[:, k:k + 1] + rot @ np.array(model.knees_fn(t.q[:, k]))
        hips = base[:, k:k + 1] + rot @ np.array(model.hips_fn(t.q[:, k]))
        # exact box: a foot sphere over [x0 - r, x1 + r] must be a radius above the top; knees, hips and
        # the base origin over [x0, x1] must be above it
        for i in range(4):
            if x0 - r <= feet[0, i] <= x1 + r:
                crossed = True
                assert feet[2, i] >= h + r - TOL, (k, i, feet[:, i])
            for pt in (knees[:, i], hips[:, i]):
                if x0 <= pt[0] <= x1:
                    assert pt[2] >= h - TOL, (k, i, pt)
        if x0 <= base[0, k] <= x1:
            assert base[2, k] >= h - TOL
        # every foot is above the ground
        assert np.all(feet[2] >= r - TOL)
    assert crossed, "no foot node over the obstacle: the check tested nothing"
    # friction pyramid, unilateral forces, no force in the air
    f = t.f.reshape(4, 3, -1)
    contact = t.contact[:-1].T  # (4, N)
    fz = f[:, 2]
    assert np.all(fz[contact] >= -TOL)
    assert np.all(np.abs(f[:, 0][contact]) <= MU * fz[contact] + TOL)
    assert np.all(np.abs(f[:, 1][contact]) <= MU * fz[contact] + TOL)
    assert np.abs(f[:, :, :][np.broadcast_to(~contact[:, None, :], f.shape)]).max() < TOL
    # stance feet do not slide
    p = t.p.reshape(4, 3, -1)
    for i in range(4):
        for k in range(t.c.shape[1] - 1):
            if t.contact[k, i] and t.contact[k + 1, i]:
                np.testing.assert_allclose(p[i, :2, k + 1], p[i, :2, k], atol=TOL)


def test_rebuild_not_needed(solver, easy_plan, obstacle_plan):
    # Both commands were solved on the one transcription the fixture built, so the build is reported
    # by at most one plan (whichever this worker solved first: pytest-xdist does not keep file order)
    # and is the solver's own build time, never a second build.
    assert solver.problem is not None and solver.build_time > 0.0
    times = [easy_plan.build_time, obstacle_plan.build_time]
    assert sum(t > 0.0 for t in times) <= 1, times
    assert all(t in (0.0, solver.build_time) for t in times), (times, solver.build_time)
    problem = solver.problem
    again = solver.solve(easy_plan.command)
    assert again.build_time == 0.0 and solver.problem is problem


def test_solution_unpacks_onto_the_variables(solver, easy_plan):
    """The vector IPOPT sees maps back onto the named variables (column-major, declaration order)."""
    from tools.trajopt.solve import VARIABLES

    t = easy_plan.trajectory
    packed = np.array(solver._pack_x(*[getattr(t, k) for k in VARIABLES])).ravel()
    for name, back in zip(VARIABLES, solver._unpack(packed)):
        np.testing.assert_array_equal(back, getattr(t, name))
    assert easy_plan.lam_g.shape == (solver.problem.opti.ng,) and np.all(np.isfinite(easy_plan.lam_g))


def test_warm_start_from_the_solution_stops_at_once(cheetah, easy_plan):
    """Started at its own solution, the warm-start solve needs almost no iterations: at most 2 from
    the primal alone (IPOPT's default multiplier start of 1 took 5-8 here), at most 1 with the
    multipliers too (IPOPT's ``warm_start_init_point``); and it returns the same plan."""
    from tools.trajopt.solve import JumpSolver
    from tools.warmstart.evaluate import DUAL_WARM_START_OPTIONS, WARM_START_OPTIONS

    warm = JumpSolver(cheetah, ipopt_options=WARM_START_OPTIONS)
    dual = JumpSolver(cheetah, ipopt_options=DUAL_WARM_START_OPTIONS)
    primal = warm.solve(easy_plan.command, guess=easy_plan.trajectory)
    both = dual.solve(easy_plan.command, guess=easy_plan.trajectory, lam_g0=easy_plan.lam_g)
    assert primal.success and both.success
    assert primal.iterations <= 2 and both.iterations <= 1
    np.testing.assert_allclose(primal.trajectory.c, easy_plan.trajectory.c, atol=1e-3)
