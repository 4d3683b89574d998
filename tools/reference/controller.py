"""The reference controller: convex MPC forces on stance legs, swing PD on swing legs.

Every control step (100 Hz, the MIMOC policy rate; the torque is then held for the physics steps
of that control step, so the logged torque is exactly the applied one):

* MPC (``mpc``) over the gait's contact schedule gives the ground reaction forces f_i of the first
  horizon step; stance legs apply τ_i = -J_iᵀ f_i (J_i the foot's 3x3 leg Jacobian, world frame).
* The whole-body refinement (``wbc``) replaces planned forces that the motors cannot produce at
  the current leg configuration by the torque-feasible forces closest to the plan's net wrench.
* Swing legs track the ``swing`` trajectory: τ_i = J_iᵀ F_pd + b_i, with b_i the leg's bias forces
  (gravity and Coriolis, MuJoCo's qfrc_bias) as feedforward.
* Stance legs add the leg's bias forces too (the legs are 60 % of go1's mass) and cancel the
  model's joint damping (qfrc_passive: go1's joints are damped 1-2 N·m·s/rad, several N·m on a
  stance knee at 0.5 m/s, which the force plan knows nothing of). Swing legs keep the damping:
  cancelling it on every leg, with the torque held over 10 ms, made go1 fall at 0.5 m/s.
* Torques are clipped to the robot's limits.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import mujoco
import numpy as np

from legged_lab.robots import RobotCfg
from legged_lab.sim.scene import default_qpos

from .gait import Gait
from .kinematics import Kinematics, RobotState
from .mpc import ConvexMPC, MPCCfg, reference_trajectory
from .srbd import GRAVITY, NX, composite_rigid_body
from .swing import SwingCfg, SwingPlanner
from .wbc import ForceRefinement, WBCCfg
from .wbid import WBIDCfg


@dataclass
class ControllerCfg:
    mpc: MPCCfg = field(default_factory=MPCCfg)
    swing: SwingCfg = field(default_factory=SwingCfg)
    wbc: WBCCfg = field(default_factory=WBCCfg)
    wbid: WBIDCfg = field(default_factory=WBIDCfg)
    """Settings of the inverse-dynamics QP (used when ``wbc.mode == "id"``)."""
    height_offset: float = 0.0
    """COM height reference relative to the default pose's, m."""
    integral_gain: tuple = (1.0, 1.0, 2.0)
    """Integral action on the velocity-tracking error (vx, vy, yaw rate), 1/s: the MPC's reference
    command is the command plus the integrated error. Without it go1 turns at 0.78 of the
    commanded yaw rate (the swing legs, 60 % of the mass, drag the body in ways the single rigid
    body does not model)."""
    integral_limit: tuple = (0.3, 0.3, 0.6)
    """Bound of the integral term (m/s, m/s, rad/s)."""
    damping_compensation: float = 1.0
    """Fraction of the model's joint damping cancelled by feedforward on stance legs."""

    def to_dict(self) -> dict:
        return asdict(self)


class ReferenceController:
    def __init__(self, model: mujoco.MjModel, robot: RobotCfg, gait: Gait, cfg: ControllerCfg | None = None,
                 control_dt: float = 0.01):
        self.model = model
        self.robot = robot
        self.gait = gait
        self.cfg = cfg or ControllerCfg()
        self.kin = Kinematics(model, robot)
        q0 = default_qpos(model, robot)
        self.body = composite_rigid_body(model, q0, robot.base_body)
        self.mpc = ConvexMPC(self.body, self.cfg.mpc)
        data = mujoco.MjData(model)
        data.qpos[:] = q0
        mujoco.mj_forward(model, data)
        s0 = self.kin.read(data)
        ground_z = s0.foot_pos[:, 2].mean()  # foot-centre height on the ground (the foot radius)
        self.com_height = float(s0.com_pos[2] - ground_z + self.kin.foot_radius) + self.cfg.height_offset
        hip_b = (s0.foot_pos - s0.base_pos) @ s0.base_rot  # base frame, rows
        hip_b[:, 2] = 0.0
        self.swing = SwingPlanner(hip_b, self.kin.foot_radius, self.com_height, self.cfg.swing)
        self.torque_limit = np.asarray(robot.per_joint(robot.torque_limit, "torque_limit"), dtype=float)
        self.last_forces = np.zeros((4, 3))
        self.integral = np.zeros(3)
        self.control_dt = control_dt
        m = self.cfg.mpc
        self.wbc = ForceRefinement(self.body.mass, m.mu, m.fz_min, m.fz_max_factor, self.torque_limit, self.cfg.wbc)
        if self.cfg.wbc.mode not in ("force", "id"):
            raise ValueError(f"controller.wbc.mode: expected 'force' or 'id', got {self.cfg.wbc.mode!r}")
        self.wbid = None
        if self.cfg.wbc.enabled and self.cfg.wbc.mode == "id":
            from .wbid import InverseDynamicsQP

            self.wbid = InverseDynamicsQP(robot, m.mu, m.fz_min, m.fz_max_factor * self.body.mass * GRAVITY,
                                          self.torque_limit, self.cfg.wbid)
        self.wbid_used = 0
        self.wbid_failed = 0

    def reset(self, data: mujoco.MjData):
        self.swing.reset(self.kin.read(data))
        self.mpc.solver = None
        self.wbc.solver = None
        if self.wbid is not None:
            self.wbid.solver = None
        self.integral = np.zeros(3)

    def mpc_state(self, s: RobotState) -> np.ndarray:
        x = np.zeros(NX)
        x[0:3] = s.base_rpy
        x[3:6] = s.com_pos
        x[6:9] = s.base_ang_vel_w
        x[9:12] = s.com_vel
        x[12] = -GRAVITY
        return x

    def compute(self, s: RobotState, t: float, command: np.ndarray) -> tuple[np.ndarray, dict]:
        """Joint torques (12,) for state ``s`` at time ``t`` under ``command`` (vx, vy, yaw rate;
        body frame), and what went into them."""
        cfg = self.cfg.mpc
        x0 = self.mpc_state(s)
        measured = np.array([s.base_lin_vel_b[0], s.base_lin_vel_b[1], s.base_ang_vel_b[2]])
        lim = np.asarray(self.cfg.integral_limit)
        self.integral = np.clip(self.integral + np.asarray(self.cfg.integral_gain) * (command - measured) * self.control_dt, -lim, lim)
        x_ref = reference_trajectory(x0, command + self.integral, self.com_height, cfg.horizon, cfg.dt)
        contact_plan = self.gait.horizon(t, cfg.dt, cfg.horizon)
        feet_rel = s.foot_pos - s.com_pos
        forces = self.mpc.solve(x0, x_ref, contact_plan, s.base_rot, feet_rel)[0]
        stance = contact_plan[0]
        leg_jac = np.stack([s.foot_jac[i][:, 3 * i : 3 * i + 3] for i in range(4)])
        tau_ff = s.bias - self.cfg.damping_compensation * s.passive
        planned = forces
        pos_des, vel_des = self.swing.targets(s, self.gait, t, command)
        whole_body = None
        if self.wbid is not None:
            qpos = np.concatenate([s.base_pos, s.base_quat, s.joint_pos])
            qvel = np.concatenate([s.base_lin_vel_w, s.base_ang_vel_b, s.joint_vel])
            whole_body = self.wbid.compute(qpos, qvel, stance, forces, feet_rel, pos_des, vel_des,
                                           self.cfg.damping_compensation * s.passive)
            self.wbid_used += whole_body is not None
            self.wbid_failed += whole_body is None
        if whole_body is not None:
            tau, forces = whole_body
        else:
            if self.cfg.wbc.enabled:
                forces = self.wbc.refine(forces, stance, feet_rel, leg_jac, tau_ff)
            f_swing = self.swing.forces(s, pos_des, vel_des)
            tau = np.zeros(12)
            for i in range(4):
                j = leg_jac[i]
                sl = slice(3 * i, 3 * i + 3)
                if stance[i]:
                    tau[sl] = -j.T @ forces[i] + tau_ff[sl]
                else:
                    tau[sl] = j.T @ f_swing[i] + s.bias[sl]
            tau = np.clip(tau, -self.torque_limit, self.torque_limit)
        self.last_forces = forces
        return tau, {"grf": forces, "grf_planned": planned, "wbc_active": self.wbc.active, "contact_plan": stance, "foot_pos_des": pos_des, "foot_vel_des": vel_des, "mpc_status": self.mpc.last_status}
