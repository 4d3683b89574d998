"""Direct transcription of the kino-dynamic jump (CasADi Opti).

Nodes k = 0..N (N intervals with time steps dt_k, parameters). Per node:

* state: CoM c (3), CoM velocity v (3; the linear momentum is m v), angular momentum about the CoM
  L (3, world axes), base orientation rpy (3, ZYX), joint positions q (12);
* controls: ground reaction forces f (12, intervals only), foot positions p (12), joint
  velocities qd (12, intervals only).

Constraints:

* dynamics, exact for forces held over each interval (as the tracking controller applies them):
  m (v+ - v) = dt (sum f + m g), c+ = c + dt (v + v+) / 2,
  L+ = L + dt sum (p_i - r z - c) x f_i (force applied at the sphere's bottom),
  rpy+ = rpy + dt E(rpy)^-1 omega+, omega = R I^-1 R^T L with the centroidal inertia I at the
  default pose (single-rigid-body rotation), q+ = q + dt qd;
* kinematic consistency: p_i = b + R feet_i(q), b = c - R com(q) (whole-body CoM of the joints);
* contact schedule: a foot in contact is on the ground (z = r) and does not slide between two
  contact nodes, its force lies in the friction pyramid (mu) with 0 <= f_z <= f_max; a foot in
  the air has f = 0 and z >= r, and at lift-off it is still where it was at the last stance node
  (so the stance interval's force acts on a foot that is on the ground throughout);
* joint limits (the planning box of ``model``), joint speed limits (``QD_FRACTION`` of the motors'), and the static joint torques
  of the stance legs, -J_i(q)^T R^T f_i, within the motor limits;
* collision avoidance: every foot, knee and hip, and the base origin, stays above the obstacle
  (plus a margin) wherever it is over it, written as z >= active (h + margin) bump(x), with bump a
  smooth (tanh) indicator of the obstacle's x extent widened by ``BUMP_PAD``, so that the exact box
  is cleared; the body stays off the ground;
* start: at rest in the default pose at c_start with heading yaw; landing: at rest, level, heading
  final_yaw, CoM inside the landing square (shrunk by ``LANDING_SLACK``), joints near default.

Cost: quadratic deviation from the reference trajectories (CoM, velocity, orientation, joints,
feet, forces; by default the heuristic's, derived from the command; ``JumpSolver.solve`` takes
another, e.g. the warm-start network's), plus small angular-momentum, joint-velocity and force-rate
terms. (The single-rigid-body rotation ignores the legs' own angular momentum; the tracked
rollouts land within a few cm of the plan anyway, see ``simulate``.)
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .command import LANDING_TOL
from .model import GRAVITY, TrajoptModel, euler_rates_from_omega, euler_zyx_to_matrix
from .schedule import Schedule

MU = 0.6  # planning friction coefficient (the simulated ground has 1.0)
FORCE_MAX_BODYWEIGHTS = 1.2  # per foot, in units of m g
TAU_FRACTION = 0.6  # planned stance torques within this fraction of the motor limits: the tracking feedback and the
# legs' own inertia (which the plan ignores) need the rest; with the full limit tracked jumps fell short
BUMP_SHARPNESS = 150.0  # 1/m
BUMP_PAD = 0.08  # m added to each side of the obstacle's x extent before the tanh indicator
MARGIN_FOOT = 0.07  # m above the obstacle, beyond the foot radius
MARGIN_KNEE = 0.07
MARGIN_HIP = 0.06
MARGIN_BASE = 0.08
BODY_MIN_HEIGHT = 0.08  # m, hips and base origin above the ground
LANDING_SLACK = 0.5  # the plan must land within this fraction of the landing square
QD_FRACTION = 1.0  # planned joint speeds within this fraction of the motor limits (0.5 made solves 10-100x slower)
LANDING_JOINT_TOL = 0.35  # rad, final joints within this of the default pose

WEIGHTS = {"c": 50.0, "v": 1.0, "rpy": 20.0, "L": 1.0, "q": 0.5, "p": 5.0, "f": 1.0, "qd": 1e-3, "df": 5.0}


def bump(x, lo, hi, k=BUMP_SHARPNESS):
    """Smooth indicator of lo <= x <= hi (tanh edges)."""
    return 0.5 * (ca.tanh(k * (x - lo)) - ca.tanh(k * (x - hi)))


@dataclass
class Variables:
    c: ca.MX
    v: ca.MX
    L: ca.MX
    rpy: ca.MX
    q: ca.MX
    f: ca.MX
    p: ca.MX
    qd: ca.MX


@dataclass
class Parameters:
    dt: ca.MX
    c_start: ca.MX
    yaw: ca.MX
    final_yaw: ca.MX
    target: ca.MX  # (2,) landing CoM xy
    z_end: ca.MX  # standing CoM height
    obstacle: ca.MX  # (4,) x0, x1, h, active
    ref: dict  # name -> MX of the reference arrays


class JumpProblem:
    """The transcription for one robot and schedule; commands enter only through parameters."""

    def __init__(self, model: TrajoptModel, schedule: Schedule):
        self.model, self.schedule = model, schedule
        self.contact = schedule.contact()
        n = self.n = schedule.n_intervals
        opti = self.opti = ca.Opti()
        m, r = model.mass, model.foot_radius
        nq = model.n_joints

        x = self.x = Variables(
            c=opti.variable(3, n + 1), v=opti.variable(3, n + 1), L=opti.variable(3, n + 1),
            rpy=opti.variable(3, n + 1), q=opti.variable(nq, n + 1), f=opti.variable(12, n),
            p=opti.variable(12, n + 1), qd=opti.variable(nq, n),
        )
        ref = {k: opti.parameter(*s) for k, s in
               {"c": (3, n + 1), "v": (3, n + 1), "rpy": (3, n + 1), "q": (nq, n + 1), "p": (12, n + 1), "f": (12, n)}.items()}
        par = self.par = Parameters(
            dt=opti.parameter(n), c_start=opti.parameter(3), yaw=opti.parameter(), final_yaw=opti.parameter(),
            target=opti.parameter(2), z_end=opti.parameter(), obstacle=opti.parameter(4), ref=ref,
        )
        g = ca.DM([0, 0, -GRAVITY])
        inertia_inv = ca.DM(np.linalg.inv(model.inertia_nominal))
        fmax = FORCE_MAX_BODYWEIGHTS * m * GRAVITY
        x0, x1, h, active = par.obstacle[0], par.obstacle[1], par.obstacle[2], par.obstacle[3]
        lo_x, hi_x = x0 - BUMP_PAD, x1 + BUMP_PAD

        for k in range(n + 1):
            rot = euler_zyx_to_matrix(x.rpy[:, k])
            qk = x.q[:, k]
            base = x.c[:, k] - rot @ model.com_fn(qk)
            feet = base + rot @ model.feet_fn(qk)
            knees = base + rot @ model.knees_fn(qk)
            hips = base + rot @ model.hips_fn(qk)
            # kinematic consistency
            opti.subject_to(ca.reshape(x.p[:, k], 3, 4) == feet)
            # joint limits
            opti.subject_to(opti.bounded(model.q_lower, qk, model.q_upper))
            # collision avoidance with the obstacle; body off the ground
            for i in range(4):
                opti.subject_to(feet[2, i] >= active * (h + r + MARGIN_FOOT) * bump(feet[0, i], lo_x, hi_x))
                opti.subject_to(knees[2, i] >= active * (h + MARGIN_KNEE) * bump(knees[0, i], lo_x, hi_x))
                opti.subject_to(hips[2, i] >= active * (h + MARGIN_HIP) * bump(hips[0, i], lo_x, hi_x) + BODY_MIN_HEIGHT)
            opti.subject_to(base[2] >= active * (h + MARGIN_BASE) * bump(base[0], lo_x, hi_x) + BODY_MIN_HEIGHT)
            # contact schedule: feet on / above the ground, no sliding
            for i in range(4):
                z = x.p[3 * i + 2, k]
                if self.contact[k, i]:
                    opti.subject_to(z == r)
                    if k < n and self.contact[k + 1, i]:
                        opti.subject_to(x.p[3 * i: 3 * i + 2, k + 1] == x.p[3 * i: 3 * i + 2, k])
                else:
                    opti.subject_to(z >= r)
                    if k > 0 and self.contact[k - 1, i]:
                        # lift-off: the foot leaves the ground only after the last stance interval
                        opti.subject_to(x.p[3 * i: 3 * i + 3, k] == x.p[3 * i: 3 * i + 3, k - 1])
            if k == n:
                break
            # forces, friction, torques
            dtk = par.dt[k]
            jac = model.leg_jac_fn(qk)
            moment = ca.DM.zeros(3)
            for i in range(4):
                fi = x.f[3 * i: 3 * i + 3, k]
                if self.contact[k, i]:
                    opti.subject_to(opti.bounded(0, fi[2], fmax))
                    opti.subject_to(opti.bounded(-MU * fi[2], fi[0], MU * fi[2]))
                    opti.subject_to(opti.bounded(-MU * fi[2], fi[1], MU * fi[2]))
                    tau = -jac[:, 3 * i: 3 * i + 3].T @ (rot.T @ fi)
                    lim = TAU_FRACTION * model.tau_limit[3 * i: 3 * i + 3]
                    opti.subject_to(opti.bounded(-lim, tau, lim))
                    arm = x.p[3 * i: 3 * i + 3, k] - ca.DM([0, 0, r]) - x.c[:, k]
                    moment = moment + ca.cross(arm, fi)
                else:
                    opti.subject_to(fi == 0)
            ftot = sum(x.f[3 * i: 3 * i + 3, k] for i in range(4))
            # dynamics
            opti.subject_to(x.v[:, k + 1] == x.v[:, k] + dtk * (ftot / m + g))
            opti.subject_to(x.c[:, k + 1] == x.c[:, k] + dtk * (x.v[:, k] + x.v[:, k + 1]) / 2)
            opti.subject_to(x.L[:, k + 1] == x.L[:, k] + dtk * moment)
            rot1 = euler_zyx_to_matrix(x.rpy[:, k + 1])
            omega = rot1 @ (inertia_inv @ (rot1.T @ x.L[:, k + 1]))
            opti.subject_to(x.rpy[:, k + 1] == x.rpy[:, k] + dtk * euler_rates_from_omega(x.rpy[:, k], omega))
            opti.subject_to(x.q[:, k + 1] == qk + dtk * x.qd[:, k])
            qd_max = QD_FRACTION * model.qd_limit
            opti.subject_to(opti.bounded(-qd_max, x.qd[:, k], qd_max))

        # start conditions
        opti.subject_to(x.c[:, 0] == par.c_start)
        opti.subject_to(x.v[:, 0] == 0)
        opti.subject_to(x.L[:, 0] == 0)
        opti.subject_to(x.rpy[:, 0] == ca.vertcat(0, 0, par.yaw))
        opti.subject_to(x.q[:, 0] == model.q_default)
        # landing conditions
        opti.subject_to(x.v[:, n] == 0)
        opti.subject_to(x.L[:, n] == 0)
        opti.subject_to(x.rpy[:, n] == ca.vertcat(0, 0, par.final_yaw))
        tol = LANDING_SLACK * LANDING_TOL
        opti.subject_to(opti.bounded(par.target - tol, x.c[:2, n], par.target + tol))
        opti.subject_to(opti.bounded(par.z_end - 0.06, x.c[2, n], par.z_end + 0.03))
        opti.subject_to(opti.bounded(model.q_default - LANDING_JOINT_TOL, x.q[:, n], model.q_default + LANDING_JOINT_TOL))

        # cost
        w = WEIGHTS
        mg = m * GRAVITY
        cost = (w["c"] * ca.sumsqr(x.c - ref["c"]) + w["v"] * ca.sumsqr(x.v - ref["v"])
                + w["rpy"] * ca.sumsqr(x.rpy - ref["rpy"]) + w["L"] * ca.sumsqr(x.L)
                + w["q"] * ca.sumsqr(x.q - ref["q"]) + w["p"] * ca.sumsqr(x.p - ref["p"])
                + w["f"] * ca.sumsqr((x.f - ref["f"]) / mg) + w["qd"] * ca.sumsqr(x.qd)
                + w["df"] * ca.sumsqr(ca.diff(x.f, 1, 1) / mg))
        opti.minimize(cost / (n + 1))
