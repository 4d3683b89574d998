"""Convex MPC: a condensed QP over a horizon of ground reaction forces, solved by OSQP.

With x_{k+1} = A x_k + B u_k (``srbd``, A and B held over the horizon at the current yaw-rotated
inertia and foot positions), the stacked states are X = Aqp x0 + Bqp U and the QP over the
forces U (12 N) is

    min  (X - Xref)ᵀ Q (X - Xref) + (U - Unom)ᵀ R (U - Unom)
    s.t. fz_min ≤ f_z ≤ fz_max, |f_x| ≤ μ f_z, |f_y| ≤ μ f_z     (stance feet, friction pyramid)
         f_z = 0 (hence f = 0 by the pyramid)                     (swing feet)

Unom carries the weight evenly on the scheduled stance feet: penalizing U itself would bias the
forces below the weight near the horizon's end (where a force hardly moves the predicted states)
and, to compensate, above it at the start (+0.7 % standing, for go1).

The constraint matrix is constant (only bounds change with the schedule) and the dense Hessian's
sparsity pattern is fixed, so one OSQP instance is set up once and updated in place each call;
OSQP warm-starts from the previous solution.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import osqp
import scipy.sparse as sp

from .srbd import GRAVITY, NU, NX, RigidBody, continuous_dynamics, discretize

FZ_ROWS = 5  # constraint rows per foot per step


@dataclass
class MPCCfg:
    horizon: int = 10
    """Steps in the horizon."""
    dt: float = 0.03
    """MPC step, s (horizon 0.3 s, about one trot cycle)."""
    mu: float = 0.6
    """Friction coefficient of the pyramid (the ground's is 1.0; the margin covers the pyramid's
    inner approximation and slip)."""
    fz_min: float = 2.0
    """Minimum normal force of a stance foot, N."""
    fz_max_factor: float = 1.5
    """Maximum normal force per stance foot, in units of the robot's weight."""
    q_weights: tuple = (20.0, 40.0, 10.0, 2.0, 2.0, 50.0, 0.5, 0.5, 1.0, 1.5, 1.5, 0.5, 0.0)
    """State weights: roll pitch yaw, x y z, ωx ωy ωz, vx vy vz, gravity. Roll and pitch are
    weighted 10-20x Di Carlo et al.'s: the swing legs (60 % of go1's mass sits in the legs) push the
    body in ways the single rigid body does not model, and at pitch weight 2 go1 trotted at 1 m/s
    pitched 0.5 rad nose-down; at 40 it holds 0.06 rad."""
    r_weight: float = 1e-5
    """Weight of the forces' deviation from the nominal (weight shared by the stance feet), 1/N²
    (Di Carlo et al. weight the forces themselves by 4e-5 at 40 kg)."""
    osqp: dict = field(default_factory=lambda: dict(eps_abs=1e-5, eps_rel=1e-5, max_iter=4000, polishing=False, verbose=False))


class ConvexMPC:
    def __init__(self, body: RigidBody, cfg: MPCCfg | None = None):
        self.body = body
        self.cfg = cfg or MPCCfg()
        n = self.cfg.horizon
        self.nv = NU * n
        # Constraint matrix: per foot per step, rows [fz, fx - μfz, fx + μfz, fy - μfz, fy + μfz].
        mu = self.cfg.mu
        block = np.array([[0, 0, 1], [1, 0, -mu], [1, 0, mu], [0, 1, -mu], [0, 1, mu]], dtype=float)
        self.a_con = sp.csc_matrix(sp.block_diag([block] * (4 * n)))
        self.ncon = self.a_con.shape[0]
        # Fixed dense upper-triangular pattern of the Hessian.
        pattern = sp.csc_matrix(np.triu(np.ones((self.nv, self.nv))))
        self._p_rows = pattern.indices.copy()
        self._p_cols = np.repeat(np.arange(self.nv), np.diff(pattern.indptr))
        self._p_pattern = pattern
        self.q_diag = np.tile(np.asarray(self.cfg.q_weights, dtype=float), n)
        self.solver: osqp.OSQP | None = None
        self.last_status = ""
        self.last_u = np.zeros(self.nv)

    def bounds(self, contact: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(l, u) of the constraint rows for a (horizon, 4) bool schedule."""
        fz_max = self.cfg.fz_max_factor * self.body.mass * GRAVITY
        c = np.asarray(contact, dtype=bool).reshape(-1)
        lo = np.zeros((c.size, FZ_ROWS))
        hi = np.zeros((c.size, FZ_ROWS))
        lo[:, 0] = np.where(c, self.cfg.fz_min, 0.0)
        hi[:, 0] = np.where(c, fz_max, 0.0)
        lo[:, 1], hi[:, 1] = -np.inf, 0.0
        lo[:, 2], hi[:, 2] = 0.0, np.inf
        lo[:, 3], hi[:, 3] = -np.inf, 0.0
        lo[:, 4], hi[:, 4] = 0.0, np.inf
        return lo.reshape(-1), hi.reshape(-1)

    def nominal(self, contact: np.ndarray) -> np.ndarray:
        """(12 N,) the weight shared evenly by each step's stance feet (zero for swing feet)."""
        c = np.asarray(contact, dtype=float)
        n_stance = np.maximum(c.sum(1, keepdims=True), 1.0)
        u = np.zeros((c.shape[0], 4, 3))
        u[:, :, 2] = c * self.body.mass * GRAVITY / n_stance
        return u.reshape(-1)

    def condensed(self, x0, rot, yaw, feet_rel):
        """(Aqp (13N, 13), Bqp (13N, 12N)) of the horizon."""
        n = self.cfg.horizon
        a, b = discretize(*continuous_dynamics(self.body, rot, yaw, feet_rel), self.cfg.dt)
        powers = [np.eye(NX)]
        for _ in range(n):
            powers.append(a @ powers[-1])
        aqp = np.vstack(powers[1:])
        bqp = np.zeros((NX * n, NU * n))
        ab = [p @ b for p in powers[:n]]
        for i in range(n):
            for j in range(i + 1):
                bqp[NX * i : NX * (i + 1), NU * j : NU * (j + 1)] = ab[i - j]
        return aqp, bqp

    def solve(self, x0: np.ndarray, x_ref: np.ndarray, contact: np.ndarray, rot: np.ndarray, feet_rel: np.ndarray) -> np.ndarray:
        """Forces (horizon, 4, 3) on the robot at the feet, world frame.

        x0 (13,) current state; x_ref (horizon, 13) reference states x1..xN; contact (horizon, 4)
        bool schedule; rot (3, 3) base orientation; feet_rel (4, 3) feet relative to the COM."""
        n = self.cfg.horizon
        aqp, bqp = self.condensed(x0, rot, x0[2], feet_rel)
        qb = self.q_diag[:, None] * bqp
        hess = 2.0 * (bqp.T @ qb)
        hess[np.diag_indices_from(hess)] += 2.0 * self.cfg.r_weight
        grad = 2.0 * qb.T @ (aqp @ x0 - np.asarray(x_ref).reshape(-1))
        grad -= 2.0 * self.cfg.r_weight * self.nominal(contact)
        lo, hi = self.bounds(contact)
        px = hess[self._p_rows, self._p_cols]
        if self.solver is None:
            self.solver = osqp.OSQP()
            p = self._p_pattern.copy()
            p.data = px
            self.solver.setup(p, grad, self.a_con, lo, hi, **self.cfg.osqp)
        else:
            self.solver.update(Px=px, q=grad, l=lo, u=hi)
        res = self.solver.solve(raise_error=False)
        self.last_status = str(res.info.status)
        u = res.x
        if u is None or not np.all(np.isfinite(u)):
            u = self.last_u  # keep the previous plan rather than command NaN
        else:
            self.last_u = u
        return np.asarray(u).reshape(n, 4, 3)


def reference_trajectory(x0: np.ndarray, command: np.ndarray, height: float, horizon: int, dt: float) -> np.ndarray:
    """(horizon, 13) reference: level body at ``height``, yaw rate and body-frame velocity from
    ``command`` (vx, vy, yaw rate), integrated from the current position and yaw."""
    vx, vy, wz = command
    yaw = x0[2]
    pos = x0[3:5].copy()
    ref = np.zeros((horizon, NX))
    for k in range(horizon):
        c, s = np.cos(yaw), np.sin(yaw)
        v_world = np.array([c * vx - s * vy, s * vx + c * vy])
        pos = pos + v_world * dt
        yaw = yaw + wz * dt
        ref[k, 2] = yaw
        ref[k, 3:5] = pos
        ref[k, 5] = height
        ref[k, 8] = wz
        ref[k, 9:11] = v_world
        ref[k, 12] = -GRAVITY
    return ref
