"""Torque-feasible force refinement."""

import numpy as np

from tools.reference.srbd import skew
from tools.reference.wbc import ForceRefinement

LIMIT = np.array([23.7, 23.7, 35.55] * 4)
FEET = np.array([[0.19, -0.13, -0.27], [0.19, 0.13, -0.27], [-0.19, -0.13, -0.27], [-0.19, 0.13, -0.27]])


def wrench(f):
    return np.concatenate([f.sum(0), sum(skew(FEET[i]) @ f[i] for i in range(4))])


def torques(jac, f):
    return np.concatenate([-jac[i].T @ f[i] for i in range(4)])


def test_feasible_plan_is_kept():
    fr = ForceRefinement(12.74, 0.6, 2.0, 1.5, LIMIT)
    jac = np.random.default_rng(0).normal(0, 0.2, (4, 3, 3))
    f = np.tile([2.0, 0.0, 31.0], (4, 1))
    assert np.array_equal(fr.refine(f, np.ones(4, bool), FEET, jac, np.zeros(12)), f)
    assert not fr.active


def test_infeasible_plan_is_redistributed():
    fr = ForceRefinement(12.74, 0.6, 2.0, 1.5, LIMIT)
    jac = np.random.default_rng(0).normal(0, 0.2, (4, 3, 3))
    f = np.tile([5.0, 0.0, 60.0], (4, 1))
    f[0] = [10.0, 0.0, 150.0]  # front-right knee and hip over their limits
    assert np.any(np.abs(torques(jac, f)) > LIMIT)
    out = fr.refine(f, np.ones(4, bool), FEET, jac, np.zeros(12))
    assert fr.active and fr.last_status == "solved"
    assert np.all(np.abs(torques(jac, out)) <= LIMIT + 1e-2)
    assert np.all(out[:, 2] >= 2.0 - 1e-3)
    assert np.all(np.abs(out[:, :2]) <= 0.6 * out[:, 2:3] + 1e-3)
    # The net force is kept (the plan's 330 N vertical, 25 N forward) within 1 %.
    assert np.allclose(wrench(out)[:3], wrench(f)[:3], atol=3.3)
