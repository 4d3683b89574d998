"""The multiplier network's training data: the kept jumps' own multipliers, which, given back with
their solution, leave IPOPT (almost) nothing to do."""

import numpy as np
import pytest

from tools.warmstart import dataset, duals


@pytest.fixture(autouse=True)
def _interpreted(monkeypatch):
    # compiling the jump NLP takes about a minute; the interpreted solver solves the same
    monkeypatch.setenv("TRAJOPT_COMPILE", "0")


def test_multipliers_restart_their_solutions(tmp_path):
    from tools.trajopt.model import load
    from tools.trajopt.solve import JumpSolver
    from tools.warmstart.encoding import Layout, time_steps
    from tools.warmstart.evaluate import DUAL_WARM_START_OPTIONS
    from tools.warmstart.sampling import from_array

    out = tmp_path / "data"
    dataset.generate(str(out), range(0, 4), workers=1, chunk=2, progress=False)
    kept = dataset.load(str(out))
    assert len(kept["seed"]), "none of the first four seeds gave a kept jump"
    bank = duals.multipliers(str(out))
    assert len(bank["seed"]) == len(kept["seed"]) and np.all(np.isfinite(bank["lam_g"]))
    model = load("mini_cheetah")
    solver = JumpSolver(model, ipopt_options=DUAL_WARM_START_OPTIONS, compiled=True)
    assert not solver.compiled
    assert bank["lam_g"].shape[1] == solver.problem.opti.ng
    assert np.abs(bank["lam_g"]).max() > 0  # some constraint is active
    cmd = from_array(bank["command"][0])
    guess = Layout(solver.schedule, model.n_joints).decode(kept["traj"][0].astype(np.float64),
                                                         time_steps(model, cmd, solver.schedule))
    plan = solver.solve(cmd, guess=guess, lam_g0=bank["lam_g"][0])
    assert plan.success and plan.iterations <= 1
    # the same multipliers of the constraints and of the variable bounds (how a variable's bound
    # multiplier is shared among several rows on that variable, e.g. a start condition and a joint
    # limit, is arbitrary: compare them in IPOPT's own, reduced form)
    tol = 1e-3 * max(1.0, np.abs(bank["lam_g"][0]).max())
    for a, b in zip(solver._simple.lam_from_full(plan.lam_g), solver._simple.lam_from_full(bank["lam_g"][0])):
        np.testing.assert_allclose(a, b, rtol=0.05, atol=tol)  # one more iteration moves them a little
