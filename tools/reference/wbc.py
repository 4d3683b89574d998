"""Whole-body refinement of the MPC forces: torque-feasible force allocation (a small QP).

The single-rigid-body MPC knows the friction cones but not the legs: a planned force may need more
joint torque than the motors have (go1's knee saturates at 35.55 N·m during fast trot), and the
clipped torque then delivers a different force, hence a wrong net wrench on the body. Given the
current leg Jacobians, this QP picks the stance forces closest to the plan's net wrench that the
motors can produce:

    min_f  ‖G (f - f_mpc)‖²_W + ε ‖f - f_mpc‖²
    s.t.   friction pyramid and fz bounds of the MPC (f = 0 on swing feet)
           -τ_max ≤ -J_iᵀ f_i + τ_ff,i ≤ τ_max        (stance legs)

with G (6 x 12) the map from foot forces to the net force and moment about the COM and τ_ff the
stance legs' feedforward (bias and damping compensation). Where the plan is feasible the answer is
the plan itself; otherwise the forces are redistributed among the stance feet. One OSQP instance
(fixed sparsity, values updated in place, warm-started).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp

from .mpc import FZ_ROWS
from .srbd import GRAVITY, skew


@dataclass
class WBCCfg:
    enabled: bool = True
    mode: str = "force"
    """"force": this module's torque-feasible force allocation; "id": the whole-body
    inverse-dynamics QP of ``wbid`` (Pinocchio), which falls back to "force" when it fails."""
    wrench_weight: tuple = (1.0, 1.0, 1.0, 10.0, 10.0, 10.0)
    """Weights of the net force (N) and moment (N·m) errors."""
    regularization: float = 1e-3
    """Weight of the per-foot deviation from the plan."""


class ForceRefinement:
    def __init__(self, mass: float, mu: float, fz_min: float, fz_max_factor: float, torque_limit: np.ndarray, cfg: WBCCfg | None = None):
        self.cfg = cfg or WBCCfg()
        self.mu = mu
        self.fz_min = fz_min
        self.fz_max = fz_max_factor * mass * GRAVITY
        self.torque_limit = np.asarray(torque_limit, dtype=float)
        block = np.array([[0, 0, 1], [1, 0, -mu], [1, 0, mu], [0, 1, -mu], [0, 1, mu]], dtype=float)
        cone = sp.block_diag([block] * 4)
        torque_pattern = sp.block_diag([np.ones((3, 3))] * 4)
        self._a = sp.csc_matrix(sp.vstack([cone, torque_pattern]))
        self._cone_rows = 4 * FZ_ROWS
        self._p_pattern = sp.csc_matrix(np.triu(np.ones((12, 12))))
        self._p_rows = self._p_pattern.indices.copy()
        self._p_cols = np.repeat(np.arange(12), np.diff(self._p_pattern.indptr))
        # Position of each torque-row entry (row, col) in the CSC data of A.
        a = self._a.tocoo()
        self._a_torque = np.flatnonzero(a.row >= self._cone_rows)  # coo order == csc order (csc input)
        self._a_torque_rc = (a.row[self._a_torque] - self._cone_rows, a.col[self._a_torque])
        self.solver: osqp.OSQP | None = None
        self.last_status = ""
        self.active = False

    def refine(self, f_mpc: np.ndarray, stance: np.ndarray, feet_rel: np.ndarray, jac: np.ndarray, tau_ff: np.ndarray) -> np.ndarray:
        """Refined forces (4, 3). f_mpc (4, 3) planned forces; stance (4,) bool; feet_rel (4, 3) feet
        relative to the COM; jac (4, 3, 3) leg Jacobians (foot position w.r.t. that leg's joints);
        tau_ff (12,) the rest of each stance leg's torque."""
        f0 = np.asarray(f_mpc, dtype=float).reshape(12)
        # Fast path: the plan is within the motors' reach (the common case).
        tau = np.concatenate([-jac[i].T @ f_mpc[i] + tau_ff[3 * i : 3 * i + 3] for i in range(4)])
        over = np.repeat(stance, 3) & (np.abs(tau) > self.torque_limit)
        if not over.any():
            self.active = False
            return np.asarray(f_mpc, dtype=float)
        self.active = True
        g = np.zeros((6, 12))
        for i in range(4):
            g[0:3, 3 * i : 3 * i + 3] = np.eye(3)
            g[3:6, 3 * i : 3 * i + 3] = skew(feet_rel[i])
        w = np.asarray(self.cfg.wrench_weight)
        hess = 2.0 * (g.T @ (w[:, None] * g)) + 2.0 * self.cfg.regularization * np.eye(12)
        grad = -hess @ f0
        lo_c = np.zeros((4, FZ_ROWS))
        hi_c = np.zeros((4, FZ_ROWS))
        lo_c[:, 0] = np.where(stance, self.fz_min, 0.0)
        hi_c[:, 0] = np.where(stance, self.fz_max, 0.0)
        lo_c[:, [1, 3]], hi_c[:, [1, 3]] = -np.inf, 0.0
        lo_c[:, [2, 4]], hi_c[:, [2, 4]] = 0.0, np.inf
        # Torque rows: -Jᵀ f ∈ [-τmax - τ_ff, τmax - τ_ff] on stance legs, free on swing legs.
        big = np.repeat(stance, 3)
        lo_t = np.where(big, -self.torque_limit - tau_ff, -np.inf)
        hi_t = np.where(big, self.torque_limit - tau_ff, np.inf)
        lo = np.concatenate([lo_c.reshape(-1), lo_t])
        hi = np.concatenate([hi_c.reshape(-1), hi_t])
        jt = np.zeros((12, 12))
        for i in range(4):
            jt[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = -jac[i].T
        ax = self._a.data.copy()
        ax[self._a_torque] = jt[self._a_torque_rc]
        px = hess[self._p_rows, self._p_cols]
        if self.solver is None:
            self.solver = osqp.OSQP()
            p = self._p_pattern.copy()
            p.data = px
            a = self._a.copy()
            a.data = ax
            self.solver.setup(p, grad, a, lo, hi, eps_abs=1e-5, eps_rel=1e-5, max_iter=4000, polishing=False, verbose=False)
        else:
            self.solver.update(Px=px, Ax=ax, q=grad, l=lo, u=hi)
        res = self.solver.solve(raise_error=False)
        self.last_status = str(res.info.status)
        if res.x is None or not np.all(np.isfinite(res.x)) or self.last_status not in ("solved", "solved inaccurate"):
            return np.asarray(f_mpc, dtype=float)  # infeasible (torque box and cone disjoint): keep the plan
        return res.x.reshape(4, 3)
