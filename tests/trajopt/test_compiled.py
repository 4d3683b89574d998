"""Our simple-bound detection gives CasADi's reduced NLP and optimum; compiled NLP functions give the
same optimum as the interpreted ones, are cached, and fall back cleanly without a compiler."""

import casadi as ca
import numpy as np
import pytest

from tools.trajopt import compiled
from tools.trajopt.command import JumpCommand
from tools.trajopt.solve import IPOPT_OPTIONS, VARIABLES, JumpSolver

EASY = JumpCommand(distance=0.35, yaw=0.0, height=0.0, jump=0.5, final_yaw=0.0)  # as in conftest


def _casadi_reference(solver, cmd):
    """The jump solved the way it was before our detection: CasADi's ``detect_simple_bounds``."""
    o = solver.problem.opti
    ref = ca.nlpsol("ref", "ipopt", {"x": o.x, "p": o.p, "f": o.f, "g": o.g},
                    {"expand": True, **IPOPT_OPTIONS, "detect_simple_bounds": True})
    plan = solver.solve(cmd)  # same parameters and guess as below
    heur = plan.heuristic
    values = solver.parameter_values(cmd, heur)
    p = solver._pack_p(*[values[k] for k in solver._par_names], *[getattr(heur.reference, k) for k in solver.problem.par.ref])
    lbg, ubg = solver._bounds(p)
    out = ref(x0=solver._pack_x(*[getattr(heur.guess, k) for k in VARIABLES]), p=p, lbg=lbg, ubg=ubg)
    return ref, out, plan


def test_own_simple_bounds_reproduce_casadi_detection(solver):
    ref, out, plan = _casadi_reference(solver, EASY)
    # the same rows left as constraints
    assert ref.get_function("nlp_g").size1_out(0) == len(solver._simple.keep) == solver.nlp.size1_in("lbg")
    assert len(solver._simple.rows) + len(solver._simple.keep) == solver.problem.opti.ng
    # the same iterates: the same solution and (full-length) multipliers, to round-off
    assert ref.stats()["iter_count"] == plan.iterations
    x = np.array(solver._pack_x(*[getattr(plan.trajectory, k) for k in VARIABLES])).ravel()
    np.testing.assert_allclose(x, np.array(out["x"]).ravel(), atol=1e-7)
    lam = np.array(out["lam_g"]).ravel()
    np.testing.assert_allclose(plan.lam_g, lam, atol=1e-6 * max(1.0, np.abs(lam).max()))


def test_multipliers_round_trip(solver, easy_plan):
    sb = solver._simple
    lam_g, lam_x = sb.lam_from_full(easy_plan.lam_g)
    assert lam_g.shape == (len(sb.keep),) and lam_x.shape == (sb.n_x,)
    # every simple row with a nonzero multiplier is the one row of its variable that is active
    _, _, _, _, which = sb.split(_p(solver, easy_plan), *_bounds(solver, easy_plan))
    back = sb.lam_to_full(lam_g, lam_x, which)
    np.testing.assert_allclose(back, easy_plan.lam_g, atol=1e-9 * max(1.0, np.abs(easy_plan.lam_g).max()))


def _p(solver, plan):
    cmd, heur = plan.command, plan.heuristic
    values = solver.parameter_values(cmd, heur)
    return np.array(solver._pack_p(*[values[k] for k in solver._par_names],
                                   *[getattr(heur.reference, k) for k in solver.problem.par.ref])).ravel()


def _bounds(solver, plan):
    return (np.array(v).ravel() for v in solver._bounds(_p(solver, plan)))


def _small_nlp():
    """A parametric Rosenbrock with a simple bound that depends on the parameter and a nonlinear constraint."""
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 1)
    f = (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2 + (x[2] - p[0]) ** 2
    g = ca.vertcat(x[0] ** 2 + x[1] ** 2, 2 * x[2] - p[0])
    return {"x": x, "p": p, "f": f, "g": g}


OPTS = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}


needs_compiler = pytest.mark.skipif(compiled.compiler() is None, reason="no C compiler here")


@needs_compiler
def test_compiled_small_nlp_same_optimum_and_cached(tmp_path, monkeypatch):
    nlp = _small_nlp()
    args = {"x0": [0.5, 0.5, 0.0], "p": 0.3, "lbg": [-np.inf, -1.0], "ubg": [1.0, 0.0]}
    interp = ca.nlpsol("small", "ipopt", nlp, OPTS)(**args)
    solver = compiled.compiled_nlpsol("small", nlp, OPTS, folder=tmp_path)
    assert solver is not None
    out = solver(**args)
    np.testing.assert_allclose(np.array(out["x"]), np.array(interp["x"]), atol=1e-12)
    assert len(list(tmp_path.glob("small_*.so"))) == 1
    # a second build finds the cached library and compiles nothing
    monkeypatch.setattr(compiled.subprocess, "run", lambda *a, **k: (_ for _ in ()).throw(AssertionError("compiled again")))
    again = compiled.compiled_nlpsol("small", nlp, OPTS, folder=tmp_path)
    np.testing.assert_allclose(np.array(again(**args)["x"]), np.array(interp["x"]), atol=1e-12)


def test_compile_failure_and_switch_fall_back(tmp_path, monkeypatch):
    nlp = _small_nlp()
    if compiled.compiler() is not None:
        monkeypatch.setattr(compiled, "FLAGS", ("-fPIC", "-shared", "--no-such-flag-for-any-compiler"))
        assert compiled.compiled_nlpsol("small", nlp, OPTS, folder=tmp_path) is None
        assert not list(tmp_path.glob("*.so"))
    monkeypatch.setenv(compiled.SWITCH_ENV, "0")
    assert compiled.compiled_nlpsol("small", nlp, OPTS, folder=tmp_path) is None


def test_jump_solver_without_a_compiler_falls_back(cheetah, easy_plan, tmp_path, monkeypatch):
    """No C compiler on the machine: ``compiled=True`` builds the interpreted solver and solves the same."""
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))  # no cc, gcc or clang
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "cache"))
    assert compiled.compiler() is None
    solver = JumpSolver(cheetah, compiled=True)
    assert not solver.compiled
    plan = solver.solve(EASY)
    assert plan.success and plan.iterations == easy_plan.iterations
    np.testing.assert_allclose(plan.trajectory.q, easy_plan.trajectory.q, atol=1e-9)


@needs_compiler
def test_compiled_jump_solver_same_plans(cheetah, solver, easy_plan, obstacle_plan):
    """The compiled jump NLP returns the interpreted solver's plans. Without a cached library this
    builds it (about a minute on two cores, once per checkout), the benchmark's own setup."""
    fast = JumpSolver(cheetah, compiled=True)
    assert fast.compiled
    for plan in (easy_plan, obstacle_plan):
        again = fast.solve(plan.command)
        assert again.iterations == plan.iterations
        np.testing.assert_allclose(again.trajectory.q, plan.trajectory.q, atol=1e-9)
        np.testing.assert_allclose(again.trajectory.f, plan.trajectory.f, atol=1e-6)
