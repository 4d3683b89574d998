"""The per-solve shortcuts give the same numbers as the code they replace: buffered CasADi
evaluations and the solve through the NLP solver's buffer (bitwise), and the heuristic's node
chain of leg IK as one compiled CasADi function (to round-off)."""

import casadi as ca
import numpy as np
import pytest

from tools.trajopt import compiled as compiled_mod
from tools.trajopt import heuristic
from tools.trajopt.buffered import Buffered
from tools.trajopt.command import JumpCommand
from tools.trajopt.heuristic import initialize
from tools.trajopt.solve import VARIABLES

CMDS = [JumpCommand(0.35, 0.0, 0.05, 0.75, 0.0), JumpCommand(0.4, 0.25, 0.08, 0.88, -0.25),
        JumpCommand(0.33, -0.2, 0.0, 0.4, 0.2)]


def test_buffered_matches_call():
    a, b = ca.SX.sym("a", 2, 3), ca.SX.sym("b", 3)
    dense = ca.vertcat(ca.vec(ca.sin(a)), b * a[0, 0])
    sparse = ca.diag(ca.vertcat(b[0] * b[1], 0, b[2]))  # structural zeros off the diagonal
    fn = ca.Function("f", [a, b], [dense, sparse])
    rng = np.random.default_rng(3)
    buf = Buffered(fn)
    for _ in range(3):
        av, bv = rng.normal(size=(2, 3)), rng.normal(size=3)
        ref = [np.array(o) for o in fn(av, bv)]
        out = buf(av, bv)
        np.testing.assert_array_equal(out[0], ref[0].ravel(order="F"))
        np.testing.assert_array_equal(out[1], ref[1].ravel(order="F"))


def _old_leg_ik(model, q0, feet_b, iters=20):
    """The IK as a plain loop (np.linalg.solve, np.clip, a break), the oracle of the node chain."""
    q = q0.copy()
    damping = 1e-4 * np.eye(3)
    for _ in range(iters):
        feet, jac = (np.array(o) for o in model.feet_jac_fn(q))
        err = feet_b - feet
        if np.abs(err).max() < 1e-5:
            break
        j = jac.reshape(3, 4, 3).transpose(1, 0, 2)
        jt = j.transpose(0, 2, 1)
        q += np.linalg.solve(jt @ j + damping, jt @ err.T[:, :, None])[..., 0].ravel()
        q = np.clip(q, model.q_lower, model.q_upper)
    return q


def _old_feet_chain(model, schedule, c, rpy, feet_start, feet_end):
    """The feet references and joint / foot guesses as the node loop written before the chain."""
    contact, n = schedule.contact(), schedule.n_intervals
    feet_b_def = np.array(model.feet_fn(model.q_default))
    touched, q_prev = np.zeros(4, bool), model.q_default.copy()
    com_prev = np.array(model.com_fn(q_prev)).ravel()
    p_ref, q_guess, p_guess = (np.zeros((12, n + 1)) for _ in range(3))
    for k in range(n + 1):
        rot = heuristic.rot_rpy(rpy[:, k])
        base = c[:, k] - rot @ com_prev
        for i in range(4):
            touched[i] |= bool(contact[k, i] and k >= schedule.first_node("flight"))
            p_ref[3 * i:3 * i + 3, k] = ((feet_end if touched[i] else feet_start)[:, i] if contact[k, i]
                                         else base + rot @ feet_b_def[:, i])
        q = model.q_default.copy() if k in (0, n) else _old_leg_ik(
            model, q_prev, rot.T @ (p_ref.reshape(4, 3, -1)[:, :, k].T - base[:, None]))
        com_prev = np.array(model.com_fn(q)).ravel()
        base = c[:, k] - rot @ com_prev
        q_guess[:, k], q_prev = q, q
        p_guess[:, k] = (base[:, None] + rot @ np.array(model.feet_fn(q))).T.ravel()
    return p_ref, q_guess, p_guess


@pytest.mark.parametrize("rear_last", [False, True])
def test_feet_chain_matches_the_node_loop(cheetah, rear_last):
    """The compiled node chain (IK with its early stop as conditionals) gives the loop's numbers to
    round-off, and so does the interpreted chain (what runs without a C compiler)."""
    sched = heuristic.Schedule(rear_last=rear_last)
    interpreted = Buffered(heuristic._feet_chain_function(cheetah, sched))
    cmds = CMDS + [JumpCommand(0.42, 0.3, 0.08, 0.9, 0.3)]  # a yawed high jump: IK far from the default
    for cmd in cmds:
        h = initialize(cheetah, cmd, sched)
        want = _old_feet_chain(cheetah, sched, h.guess.c, h.guess.rpy, h.feet_start, h.feet_end)
        for got, w in zip((h.reference.p, h.guess.q, h.guess.p), want):
            np.testing.assert_allclose(got, w, rtol=0, atol=1e-12)
        outs = interpreted(h.guess.c, h.guess.rpy, h.feet_start, h.feet_end)
        for got, w in zip(outs, want):
            np.testing.assert_allclose(got.reshape(12, -1, order="F"), w, rtol=0, atol=1e-12)
    # with a C compiler the heuristic runs the compiled library, else the interpreted chain
    compiled = compiled_mod.enabled() and compiled_mod.compiler() is not None
    assert heuristic._feet_chain(cheetah, sched).fn.class_name() == ("External" if compiled else "MXFunction")


def test_default_pose_cache(cheetah):
    feet_b, com_b = heuristic._default_pose(cheetah)
    np.testing.assert_array_equal(feet_b, np.array(cheetah.feet_fn(cheetah.q_default)))
    np.testing.assert_array_equal(com_b, np.array(cheetah.com_fn(cheetah.q_default)).ravel())
    with pytest.raises(ValueError):
        feet_b[0, 0] = 1.0  # shared between calls: read-only
    # the initializer does not change across calls (no state leaks through the cached arrays)
    a, b = initialize(cheetah, CMDS[1], heuristic.Schedule()), initialize(cheetah, CMDS[1], heuristic.Schedule())
    for k in ("c", "q", "p", "f"):
        np.testing.assert_array_equal(getattr(a.guess, k), getattr(b.guess, k))
        np.testing.assert_array_equal(getattr(a.reference, k), getattr(b.reference, k))


def _call_as_before(solver, cmd, plan):
    """The solve's NLP call the way it was written before the buffers: DM arguments, a plain call."""
    heur = plan.heuristic
    values = solver.parameter_values(cmd, heur)
    p = solver._pack_p(*[values[k] for k in solver._par_names], *[getattr(heur.reference, k) for k in solver.problem.par.ref])
    lbg, ubg = (np.array(v).ravel() for v in solver._bounds(p))
    p = np.array(p).ravel()
    lbx, ubx, lbg_r, ubg_r, _ = solver._simple.split(p, lbg, ubg)
    out = solver.nlp(x0=solver._pack_x(*[getattr(heur.guess, k) for k in VARIABLES]), p=p, lbx=lbx, ubx=ubx,
                     lbg=lbg_r, ubg=ubg_r)
    return np.array(out["x"]).ravel(), solver.nlp.stats()["iter_count"]


def test_buffered_solve_bitwise_as_call(solver):
    cmd = CMDS[2]
    plan = solver.solve(cmd)
    x, iters = _call_as_before(solver, cmd, plan)
    assert plan.success and plan.iterations == iters
    np.testing.assert_array_equal(np.array(solver._pack_x(*[getattr(plan.trajectory, k) for k in VARIABLES])).ravel(), x)
    # warm-started from the plan with its multipliers, the result does not alias the buffers
    again = solver.solve(cmd, guess=plan.trajectory, lam_g0=plan.lam_g)
    assert again.success and again.iterations <= plan.iterations
    np.testing.assert_array_equal(plan.trajectory.c, solver.solve(cmd).trajectory.c)
