"""Build the jump problem once per robot and schedule, then solve it for any command.

``JumpSolver(model).solve(command)`` sets the command-dependent parameters (time steps,
references, start / landing / obstacle data) and the heuristic initial guess, and runs IPOPT on
the already-built problem (the NLP and its derivatives are built on the first solve only).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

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
}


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

    def save(self, path: str) -> None:
        np.savez(path, robot=self.robot, command=np.array(list(self.command.as_dict().values())),
                 status=self.status, solve_time=self.solve_time, **self.trajectory.to_dict())


class JumpSolver:
    def __init__(self, model: TrajoptModel, schedule: Schedule | None = None, ipopt_options: dict | None = None):
        self.model = model
        self.schedule = schedule or Schedule()
        t0 = time.perf_counter()
        self.problem = JumpProblem(model, self.schedule)
        self.problem.opti.solver("ipopt", {"expand": True, **IPOPT_OPTIONS, **(ipopt_options or {})})
        self.build_time = time.perf_counter() - t0
        self._built_reported = False

    def solve(self, cmd: JumpCommand, guess: Trajectory | None = None, reference: Trajectory | None = None) -> JumpPlan:
        """Solve for ``cmd``. ``guess`` replaces the heuristic initial guess (a warm start);
        ``reference`` replaces the heuristic reference trajectories of the cost (tracking mode: the
        cost is then the deviation from that trajectory, under all the same constraints). Both must
        be on this solver's schedule with the command's time steps (``heuristic.timing``)."""
        pr, opti, model = self.problem, self.problem.opti, self.model
        heur = initialize(model, cmd, self.schedule)
        ref = heur.reference if reference is None else reference
        guess = heur.guess if guess is None else guess
        for name, tr in (("guess", guess), ("reference", ref)):
            if tr.q.shape != heur.guess.q.shape or not np.allclose(tr.dt, heur.reference.dt):
                raise ValueError(f"JumpSolver.solve: {name} has q {tr.q.shape} and dt {np.round(tr.dt, 4)}; expected q "
                                 f"{heur.guess.q.shape} and the command's time steps {np.round(heur.reference.dt, 4)}")
        par, x = pr.par, pr.x
        opti.set_value(par.dt, heur.reference.dt)
        opti.set_value(par.c_start, heur.c_start)
        opti.set_value(par.yaw, cmd.yaw)
        opti.set_value(par.final_yaw, cmd.final_yaw)
        opti.set_value(par.target, np.array(cmd.landing_target()))
        opti.set_value(par.z_end, heur.c_end[2])
        (x0, x1), _, (_, h) = cmd.obstacle_box()
        opti.set_value(par.obstacle, np.array([x0, x1, h, 1.0 if cmd.has_obstacle else 0.0]))
        for name, p in par.ref.items():
            opti.set_value(p, getattr(ref, name))
        for name in ("c", "v", "L", "rpy", "q", "f", "p", "qd"):
            opti.set_initial(getattr(x, name), getattr(guess, name))

        t0 = time.perf_counter()
        try:
            sol = opti.solve()
            values = sol.value
            ok = True
        except RuntimeError:
            values = opti.debug.value
            ok = False
        solve_time = time.perf_counter() - t0
        stats = opti.stats()
        status = stats.get("return_status", "unknown")
        ok = ok and status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        traj = Trajectory(heur.reference.dt.copy(), heur.reference.contact.copy(),
                          *[np.array(values(getattr(x, k))).reshape(getattr(guess, k).shape)
                            for k in ("c", "v", "L", "rpy", "q", "f", "p", "qd")])
        g = np.array(values(opti.g)).ravel()
        lbg, ubg = np.array(values(opti.lbg)).ravel(), np.array(values(opti.ubg)).ravel()
        viol = float(max(np.max(np.maximum(lbg - g, 0), initial=0), np.max(np.maximum(g - ubg, 0), initial=0)))
        build_time = 0.0 if self._built_reported else self.build_time
        self._built_reported = True
        return JumpPlan(cmd, model.robot.name, traj, heur, ok, status, int(stats.get("iter_count", -1)),
                        solve_time, build_time, viol)
