"""Whole-body inverse-dynamics QP on Pinocchio's rigid-body model (``wbc.mode = "id"``).

Where the force refinement (``wbc.ForceRefinement``) only bounds the stance legs' torques under a
quasi-static ``tau = -J^T f + bias`` map, this QP solves for joint accelerations and contact forces
together with the full floating-base dynamics, so the swing legs' inertia and the legs' motion
enter the torques, and every torque (swing legs too) stays within the motors' limits:

    variables  x = (qdd (nv), f (4 x 3))
    min   w_sw sum_swing ||J_i qdd + Jd_i v - a_i*||^2 + ||G (f - f_mpc)||^2_W + eps_f ||f - f_mpc||^2 + eps_q ||qdd||^2
    s.t.  M_b qdd + h_b = J_b^T f                       (floating base: the 6 unactuated rows)
          J_i qdd + Jd_i v = 0                          (stance feet do not slip)
          friction pyramid and fz bounds; f = 0 on swing feet
          -tau_max <= M_j qdd + h_j - J_j^T f - p_j <= tau_max

with ``a_i* = Kp (p_des - p) + Kd (v_des - v)`` the swing feet's Cartesian PD accelerations and
``p_j`` the joint damping compensated on stance legs. The torque is then
``tau = M_j qdd + h_j - J_j^T f - p_j``. M, h, J and Jd v come from Pinocchio on a model parsed
from the same MJCF that MuJoCo simulates (``build_spec(robot).to_xml()``); the test checks M and h
against MuJoCo's. Velocities follow Pinocchio's free-flyer convention (base linear velocity in the
base frame), converted from MuJoCo's (world frame) here.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import mujoco
import numpy as np
import osqp
import scipy.sparse as sp

from legged_lab.robots import RobotCfg

from .mpc import FZ_ROWS
from .srbd import skew


@dataclass
class WBIDCfg:
    swing_kp: float = 900.0
    """Swing-foot position gain, 1/s^2 (30 rad/s bandwidth)."""
    swing_kd: float = 60.0
    """Swing-foot velocity gain, 1/s (critically damped at swing_kp)."""
    swing_weight: float = 1.0
    wrench_weight: tuple = (1.0, 1.0, 1.0, 10.0, 10.0, 10.0)
    force_regularization: float = 1e-3
    accel_regularization: float = 1e-5


def pinocchio_model(robot: RobotCfg):
    """(pinocchio Model, foot frame ids, joint map) from the MJCF of ``build_spec(robot)``; foot
    frames at the foot sphere centres; ``joint_map[k]`` is the Pinocchio index (0..11, after the
    free flyer) of the robot's joint k (the MJCF's body order can differ from the robot's)."""
    import pinocchio as pin

    from legged_lab.sim.scene import build_spec

    spec = build_spec(robot)
    mj = spec.compile()
    xml = spec.to_xml()
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "robot.xml")
        with open(path, "w") as f:
            f.write(xml)
        model = pin.buildModelFromMJCF(path)
    if model.nv != mj.nv:
        raise ValueError(f"robot {robot.name!r}: Pinocchio parsed nv={model.nv}, MuJoCo has nv={mj.nv}")
    names = [model.names[i] for i in range(2, model.njoints)]
    if sorted(names) != sorted(robot.joint_names) or any(model.joints[i].nv != 1 for i in range(2, model.njoints)):
        raise ValueError(f"robot {robot.name!r}: Pinocchio's joints {names} are not the robot's {robot.joint_names}")
    frames = []
    for body in robot.foot_bodies:
        b = mj.body(body).id
        spheres = [g for g in range(mj.ngeom) if mj.geom_bodyid[g] == b and mj.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
        parent = model.getFrameId(body)
        if parent >= model.nframes:
            raise ValueError(f"robot {robot.name!r}: body frame {body!r} not in the Pinocchio model")
        pf = model.frames[parent]
        placement = pf.placement * pin.SE3(np.eye(3), mj.geom_pos[spheres[0]].copy())
        frames.append(model.addFrame(pin.Frame(f"{body}_foot", pf.parentJoint, parent, placement, pin.FrameType.OP_FRAME)))
    joint_map = np.array([names.index(n) for n in robot.joint_names])
    return model, frames, joint_map


def mujoco_to_pinocchio(qpos: np.ndarray, qvel: np.ndarray, joint_map: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Robot state (MuJoCo free joint: world linear velocity, w x y z; joints in the robot's order)
    to Pinocchio's (local linear velocity, x y z w; joints in the model's order)."""
    q = np.asarray(qpos, dtype=float).copy()
    q[3:7] = [qpos[4], qpos[5], qpos[6], qpos[3]]
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(qpos[3:7], dtype=float))
    v = np.asarray(qvel, dtype=float).copy()
    v[0:3] = rot.reshape(3, 3).T @ qvel[0:3]
    if joint_map is not None:
        q[7 + joint_map] = qpos[7:]
        v[6 + joint_map] = qvel[6:]
    return q, v


class InverseDynamicsQP:
    def __init__(self, robot: RobotCfg, mu: float, fz_min: float, fz_max: float, torque_limit: np.ndarray,
                 cfg: WBIDCfg | None = None):
        import pinocchio as pin

        self.pin = pin
        self.cfg = cfg or WBIDCfg()
        self.model, self.foot_frames, self.joint_map = pinocchio_model(robot)
        self.data = self.model.createData()
        self.nv = self.model.nv
        self.mu, self.fz_min, self.fz_max = mu, fz_min, fz_max
        self.torque_limit = np.asarray(torque_limit, dtype=float)
        self._limit_pin = np.zeros(12)
        self._limit_pin[self.joint_map] = self.torque_limit
        nv, nx = self.nv, self.nv + 12
        self.nx = nx
        # Constraint rows: 6 base dynamics, 12 no-slip, 20 cone, 12 torque (dense blocks, fixed pattern).
        self.n_rows = 6 + 12 + 4 * FZ_ROWS + 12
        pattern = np.zeros((self.n_rows, nx))
        pattern[0:6, :] = 1
        pattern[6:18, :nv] = 1
        block = np.array([[0, 0, 1], [1, 0, -mu], [1, 0, mu], [0, 1, -mu], [0, 1, mu]], dtype=float)
        self._cone = np.kron(np.eye(4), block)
        pattern[18 : 18 + 4 * FZ_ROWS, nv:] = np.abs(self._cone) > 0
        pattern[18 + 4 * FZ_ROWS :, :] = 1
        self._a_pattern = sp.csc_matrix(pattern)
        self._p_pattern = sp.csc_matrix(np.triu(np.ones((nx, nx))))
        a = self._a_pattern.tocoo()
        self._a_rc = (a.row, a.col)
        p = self._p_pattern.tocoo()
        self._p_rc = (p.row, p.col)
        self.solver: osqp.OSQP | None = None
        self.last_status = ""
        self.last_qdd = np.zeros(nv)

    def compute(self, qpos, qvel, stance, f_mpc, feet_rel, foot_pos_des, foot_vel_des, passive) -> tuple[np.ndarray, np.ndarray] | None:
        """(tau (12,), forces (4, 3)) or None if the QP fails (the caller falls back).

        qpos/qvel MuJoCo's; stance (4,) bool; f_mpc (4, 3) planned forces (world); feet_rel
        (4, 3) feet relative to the COM (world); foot_pos_des/vel_des (4, 3) swing targets
        (world); passive (12,) MuJoCo's qfrc_passive on the robot's joints."""
        pin, m, d, cfg = self.pin, self.model, self.data, self.cfg
        nv = self.nv
        q, v = mujoco_to_pinocchio(qpos, qvel, self.joint_map)
        pin.computeAllTerms(m, d, q, v)
        M = d.M.copy()
        M = np.triu(M) + np.triu(M, 1).T
        h = d.nle.copy()
        pin.forwardKinematics(m, d, q, v, np.zeros(nv))
        pin.updateFramePlacements(m, d)
        J = np.zeros((12, nv))
        dJv = np.zeros(12)
        p = np.zeros((4, 3))
        pv = np.zeros((4, 3))
        rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for i, fid in enumerate(self.foot_frames):
            J[3 * i : 3 * i + 3] = pin.computeFrameJacobian(m, d, q, fid, rf)[:3]
            dJv[3 * i : 3 * i + 3] = pin.getFrameClassicalAcceleration(m, d, fid, rf).linear
            p[i] = d.oMf[fid].translation
            pv[i] = pin.getFrameVelocity(m, d, fid, rf).linear
        pj = np.zeros(12)  # Pinocchio's joint order from here on
        pj[self.joint_map] = np.where(np.repeat(stance, 3), np.asarray(passive, dtype=float), 0.0)
        # --- objective ---
        H = np.zeros((self.nx, self.nx))
        g = np.zeros(self.nx)
        w_sw = cfg.swing_weight
        for i in range(4):
            if stance[i]:
                continue
            Ji = J[3 * i : 3 * i + 3]
            a_des = cfg.swing_kp * (foot_pos_des[i] - p[i]) + cfg.swing_kd * (foot_vel_des[i] - pv[i])
            r = dJv[3 * i : 3 * i + 3] - a_des
            H[:nv, :nv] += 2 * w_sw * Ji.T @ Ji
            g[:nv] += 2 * w_sw * Ji.T @ r
        G = np.zeros((6, 12))
        for i in range(4):
            G[0:3, 3 * i : 3 * i + 3] = np.eye(3)
            G[3:6, 3 * i : 3 * i + 3] = skew(feet_rel[i])
        W = np.asarray(cfg.wrench_weight)
        Hf = 2 * G.T @ (W[:, None] * G) + 2 * cfg.force_regularization * np.eye(12)
        f0 = np.asarray(f_mpc, float).reshape(12)
        H[nv:, nv:] += Hf
        g[nv:] += -Hf @ f0
        H[:nv, :nv] += 2 * cfg.accel_regularization * np.eye(nv)
        # --- constraints ---
        A = np.zeros((self.n_rows, self.nx))
        lo = np.zeros(self.n_rows)
        hi = np.zeros(self.n_rows)
        A[0:6, :nv] = M[:6]
        A[0:6, nv:] = -J[:, :6].T
        lo[0:6] = hi[0:6] = -h[:6]
        A[6:18, :nv] = J
        st = np.repeat(stance, 3)
        lo[6:18] = np.where(st, -dJv, -np.inf)
        hi[6:18] = np.where(st, -dJv, np.inf)
        c0 = 18
        A[c0 : c0 + 4 * FZ_ROWS, nv:] = self._cone
        lc = np.zeros((4, FZ_ROWS))
        hc = np.zeros((4, FZ_ROWS))
        lc[:, 0] = np.where(stance, self.fz_min, 0.0)
        hc[:, 0] = np.where(stance, self.fz_max, 0.0)
        lc[:, [1, 3]], hc[:, [1, 3]] = -np.inf, 0.0
        lc[:, [2, 4]], hc[:, [2, 4]] = 0.0, np.inf
        lo[c0 : c0 + 4 * FZ_ROWS], hi[c0 : c0 + 4 * FZ_ROWS] = lc.reshape(-1), hc.reshape(-1)
        t0 = c0 + 4 * FZ_ROWS
        A[t0:, :nv] = M[6:]
        A[t0:, nv:] = -J[:, 6:].T
        lo[t0:] = -self._limit_pin - h[6:] + pj
        hi[t0:] = self._limit_pin - h[6:] + pj
        ax = A[self._a_rc]
        px = H[self._p_rc]
        if self.solver is None:
            self.solver = osqp.OSQP()
            P = self._p_pattern.copy()
            P.data = px
            Am = self._a_pattern.copy()
            Am.data = ax
            self.solver.setup(P, g, Am, lo, hi, eps_abs=1e-5, eps_rel=1e-5, max_iter=4000, polishing=False, verbose=False)
        else:
            self.solver.update(Px=px, Ax=ax, q=g, l=lo, u=hi)
        res = self.solver.solve(raise_error=False)
        self.last_status = str(res.info.status)
        if res.x is None or not np.all(np.isfinite(res.x)) or self.last_status not in ("solved", "solved inaccurate"):
            return None
        qdd, f = res.x[:nv], res.x[nv:]
        self.last_qdd = qdd
        tau = (M[6:] @ qdd + h[6:] - J[:, 6:].T @ f - pj)[self.joint_map]
        return np.clip(tau, -self.torque_limit, self.torque_limit), f.reshape(4, 3)
