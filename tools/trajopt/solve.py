"""Build the jump problem once per robot and schedule, then solve it for any command.

``JumpSolver(model).solve(command)`` sets the command-dependent parameters (time steps,
references, start / landing / obstacle data) and the heuristic initial guess, and runs IPOPT on
the already-built problem.

The transcription is written with ``casadi.Opti``, but solves call the NLP solver directly with
numeric vectors: Opti's per-solve bookkeeping (re-evaluating the parameter-dependent bounds and
every accessor symbolically) cost ~15 ms a solve, as much as two IPOPT iterations, which is most
of a warm-started solve. Constraints on single variables with constant bounds (joint and speed
limits, zero swing forces, feet on the ground) go to IPOPT as variable bounds
(``detect_simple_bounds``): a smaller KKT system, and on the hard commands fewer iterations
(200 -> 93-140 on obstacle jumps; same optimum). The detection is our own (``compiled.SimpleBounds``,
the same rows as CasADi's ``detect_simple_bounds``), so that the reduced NLP can also be solved with
compiled C functions (``JumpSolver(compiled=True)``, see ``compiled``): the same NLP, its Hessian and
Jacobian evaluated 2.5x faster.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import compiled as _compiled
from .buffered import Buffered
from .command import JumpCommand
from .heuristic import Heuristic, Trajectory, initialize
from .model import TrajoptModel
from .problem import JumpProblem
from .schedule import Schedule

IPOPT_OPTIONS = {
    "ipopt.max_iter": 200,  # beyond this the rare late convergences cost more time than they add plans
    "ipopt.tol": 1e-5,
    "ipopt.constr_viol_tol": 1e-5,
    "ipopt.acceptable_tol": 1e-3,
    "ipopt.acceptable_constr_viol_tol": 1e-4,
    "ipopt.acceptable_iter": 10,
    "ipopt.mu_strategy": "adaptive",
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    # the parameters' multipliers are never read; computing them costs a gradient evaluation of the
    # whole NLP after every solve (~0.3 ms; the other outputs are bitwise the same without it)
    "calc_lam_p": False,
    # MUMPS pivots for sparsity only; IPOPT raises the tolerance (up to mumps_pivtolmax) when a solve
    # comes out inaccurate. ~15% off every setup's mean solve against the default pivot tolerance.
    "ipopt.mumps_pivtol": 0.0,
}
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
VARIABLES = ("c", "v", "L", "rpy", "q", "f", "p", "qd")


@dataclass
class JumpPlan:
    command: JumpCommand
    robot: str
    trajectory: Trajectory
    heuristic: Heuristic
    success: bool  # IPOPT converged (solved or solved to acceptable level)
    status: str
    iterations: int
    solve_time: float  # s, IPOPT wall time (problem already built)
    build_time: float  # s, building the transcription (0 when reused)
    max_violation: float  # largest constraint violation at the returned point
    lam_g: np.ndarray | None = None  # (n_constraints,) constraint multipliers at the returned point

    def save(self, path: str) -> None:
        np.savez(path, robot=self.robot, command=np.array(list(self.command.as_dict().values())),
                 status=self.status, solve_time=self.solve_time, **self.trajectory.to_dict())


class JumpSolver:
    def __init__(self, model: TrajoptModel, schedule: Schedule | None = None, ipopt_options: dict | None = None,
                 compiled: bool = False):
        """``compiled``: evaluate the NLP functions as compiled C (cached, see ``compiled``); falls back
        to CasADi's interpreted SX functions without a C compiler (``self.compiled`` says which runs)."""
        self.model = model
        self.schedule = schedule or Schedule()
        t0 = time.perf_counter()
        pr = self.problem = JumpProblem(model, self.schedule)
        opti, x, par = pr.opti, pr.x, pr.par
        options = {**IPOPT_OPTIONS, **(ipopt_options or {})}
        # the NLP in SX (Opti's MX expanded), single-variable rows moved to variable bounds
        nlp_sx = ca.Function("nlp", [opti.x, opti.p], [opti.f, opti.g]).expand()
        xs, ps = ca.SX.sym("x", opti.nx), ca.SX.sym("p", opti.np)
        f, g = nlp_sx(xs, ps)
        self._simple = _compiled.SimpleBounds(xs, ps, g)
        nlp = {"x": xs, "p": ps, "f": f, "g": self._simple.reduced(g)}
        self.nlp = _compiled.compiled_nlpsol("jump", nlp, options) if compiled else None
        self.compiled = self.nlp is not None
        if self.nlp is None:
            self.nlp = ca.nlpsol("jump", "ipopt", nlp, options)
        variables = [getattr(x, k) for k in VARIABLES]
        self._pack_x = ca.Function("pack_x", variables, [opti.x])
        self._shapes = [v.shape for v in variables]
        self._offsets = np.cumsum([0] + [v.numel() for v in variables])
        self._par_names = ("dt", "c_start", "yaw", "final_yaw", "target", "z_end", "obstacle")
        parameters = [getattr(par, k) for k in self._par_names] + list(par.ref.values())
        # every parameter must be an input, else the Function has free variables and fails here
        self._pack_p = ca.Function("pack_p", parameters, [opti.p])
        self._bounds = ca.Function("bounds", [opti.p], [opti.lbg, opti.ubg])
        # the per-solve calls through buffers (no DM conversions; the same numbers)
        self._pack_p_buf, self._pack_x_buf = Buffered(self._pack_p), Buffered(self._pack_x)
        self._bounds_buf, self._nlp_buf = Buffered(self._bounds), Buffered(self.nlp)
        self._ref_names = tuple(par.ref)
        self._nlp_out = {k: self.nlp.index_out(k) for k in ("x", "g", "lam_x", "lam_g")}
        if [self.nlp.name_in(i) for i in range(8)] != ["x0", "p", "lbx", "ubx", "lbg", "ubg", "lam_x0", "lam_g0"]:
            raise RuntimeError(f"JumpSolver: unexpected nlpsol inputs {self.nlp.name_in()}")
        self.build_time = time.perf_counter() - t0
        self._built_reported = False

    def _unpack(self, xs: np.ndarray) -> list[np.ndarray]:
        """Opti's x is the variables' column-major vecs, concatenated in declaration order."""
        return [xs[a:b].reshape(shape, order="F") for a, b, shape in zip(self._offsets[:-1], self._offsets[1:], self._shapes)]

    @staticmethod
    def parameter_values(cmd: JumpCommand, heur: Heuristic) -> dict:
        """The command-dependent parameters of the NLP by name (``_par_names``), before packing."""
        (x0, x1), _, (_, h) = cmd.obstacle_box()
        return {"dt": heur.reference.dt, "c_start": heur.c_start, "yaw": cmd.yaw, "final_yaw": cmd.final_yaw,
                "target": np.array(cmd.landing_target()), "z_end": heur.c_end[2],
                "obstacle": np.array([x0, x1, h, 1.0 if cmd.has_obstacle else 0.0])}

    def solve(self, cmd: JumpCommand, guess: Trajectory | None = None, reference: Trajectory | None = None,
              lam_g0: np.ndarray | None = None) -> JumpPlan:
        """Solve for ``cmd``. ``guess`` replaces the heuristic initial guess (a warm start);
        ``reference`` replaces the heuristic reference trajectories of the cost (tracking mode: the
        cost is then the deviation from that trajectory, under all the same constraints). Both must
        be on this solver's schedule with the command's time steps (``heuristic.timing``).
        ``lam_g0`` (n_constraints,) starts the constraint multipliers (0 when not given)."""
        model = self.model
        heur = initialize(model, cmd, self.schedule)
        ref = heur.reference if reference is None else reference
        guess = heur.guess if guess is None else guess
        dt = heur.reference.dt
        for name, tr in (("guess", guess), ("reference", ref)):
            # np.allclose's test (|a - b| <= 1e-8 + 1e-5 |b|) without its overhead
            if tr.q.shape != heur.guess.q.shape or tr.dt.shape != dt.shape or not (
                    tr.dt is dt or np.all(np.abs(tr.dt - dt) <= 1e-8 + 1e-5 * np.abs(dt))):
                raise ValueError(f"JumpSolver.solve: {name} has q {tr.q.shape} and dt {np.round(tr.dt, 4)}; expected q "
                                 f"{heur.guess.q.shape} and the command's time steps {np.round(dt, 4)}")
        values = self.parameter_values(cmd, heur)
        pp = self._pack_p_buf
        for i, k in enumerate(self._par_names):
            pp.set(i, values[k])
        for i, k in enumerate(self._ref_names, start=len(self._par_names)):
            pp.set(i, getattr(ref, k))
        p = pp.run()[0]
        lbg, ubg = self._bounds_buf(p)
        simple = self._simple
        lbx, ubx, lbg_r, ubg_r, which = simple.split(p, lbg, ubg)
        px = self._pack_x_buf
        for i, k in enumerate(VARIABLES):
            px.set(i, getattr(guess, k))
        nlp = self._nlp_buf
        for i, a in enumerate((px.run()[0], p, lbx, ubx, lbg_r, ubg_r)):
            nlp.inputs[i][:] = a
        if lam_g0 is not None:
            nlp.inputs[7][:], nlp.inputs[6][:] = simple.lam_from_full(np.asarray(lam_g0, dtype=float))
        else:  # the solver's defaults
            nlp.inputs[6][:] = 0.0
            nlp.inputs[7][:] = 0.0

        t0 = time.perf_counter()
        res = nlp.run()
        solve_time = time.perf_counter() - t0
        stats = nlp.stats()
        status = stats.get("return_status", "unknown")
        names = self._nlp_out
        xs, g = res[names["x"]].copy(), res[names["g"]]
        traj = Trajectory(dt.copy(), heur.reference.contact.copy(), *self._unpack(xs))
        viol = float(max(np.max(np.maximum(lbg_r - g, 0), initial=0), np.max(np.maximum(g - ubg_r, 0), initial=0),
                         np.max(np.maximum(lbx - xs, 0), initial=0), np.max(np.maximum(xs - ubx, 0), initial=0)))
        lam_g = simple.lam_to_full(res[names["lam_g"]], res[names["lam_x"]], which)
        ok = status in CONVERGED and bool(np.all(np.isfinite(xs)))
        build_time = 0.0 if self._built_reported else self.build_time
        self._built_reported = True
        return JumpPlan(cmd, model.robot.name, traj, heur, ok, status, int(stats.get("iter_count", -1)),
                        solve_time, build_time, viol, lam_g)
