"""Swing legs: Raibert-style footholds, a swing trajectory, and Cartesian PD through Jᵀ.

Foothold (world, xy), as in Di Carlo et al. 2018 / Raibert 1986:

    p_f = hip(t_td) + v_cmd T_stance / 2 + k_v (v - v_cmd) + ½ (h / g) (v × ω_cmd)

where ``hip(t_td)`` is the hip's nominal foot point (the default pose's foot, base frame) carried
to touchdown at the current velocity, and turned by the commanded yaw rate to mid-stance. The swing trajectory runs from
the liftoff point to the foothold with a smoothstep in xy and two smoothsteps in z (up to the apex
at mid-swing, down to the ground); it is re-planned every control step as the foothold moves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gait import Gait
from .kinematics import RobotState
from .srbd import GRAVITY, rot_z


@dataclass
class SwingCfg:
    height: float = 0.08
    """Apex height of the swing above the liftoff/touchdown height, m."""
    k_v: float = 0.05
    """Velocity feedback of the foothold, s."""
    touchdown_depth: float = 0.01
    """The trajectory ends this far below the ground, so that a foot lagging its target still
    lands on schedule, m."""
    max_reach: float = 0.18
    """Largest foothold offset from the hip's nominal point, m."""
    kp: tuple = (600.0, 600.0, 400.0)
    """Cartesian stiffness, N/m."""
    kd: tuple = (12.0, 12.0, 10.0)
    """Cartesian damping, N·s/m."""


def smoothstep(s):
    s = np.clip(s, 0.0, 1.0)
    return 3 * s * s - 2 * s**3, 6 * s * (1 - s)


class SwingPlanner:
    def __init__(self, hip_nominal_b: np.ndarray, ground_z: float, height: float, cfg: SwingCfg | None = None):
        self.hip_b = np.asarray(hip_nominal_b, dtype=float)  # (4, 3), base frame
        self.ground_z = ground_z  # foot-centre height when touching flat ground
        self.body_height = height
        self.cfg = cfg or SwingCfg()
        self.liftoff = None  # (4, 3)
        self.was_stance = np.ones(4, dtype=bool)

    def reset(self, state: RobotState):
        self.liftoff = state.foot_pos.copy()
        self.was_stance[:] = True

    def footholds(self, state: RobotState, gait: Gait, t: float, command: np.ndarray) -> np.ndarray:
        """(4, 3) touchdown points, world."""
        cfg = self.cfg
        s = gait.swing_progress(t)
        t_left = (1.0 - s) * gait.swing_time
        yaw = state.base_rpy[2]
        v = state.base_lin_vel_w
        r = rot_z(yaw)
        v_cmd = r @ np.array([command[0], command[1], 0.0])
        out = np.zeros((4, 3))
        for i in range(4):
            base_td = state.base_pos + v * t_left[i]
            # carried to mid-stance by the commanded yaw rate, as v_cmd T_stance / 2 does for translation
            hip = base_td + rot_z(yaw + command[2] * (t_left[i] + gait.stance_time / 2)) @ self.hip_b[i]
            off = v_cmd * gait.stance_time / 2 + cfg.k_v * (v - v_cmd)
            off += 0.5 * self.body_height / GRAVITY * np.cross(v, np.array([0.0, 0.0, command[2]]))
            off[2] = 0.0
            n = np.linalg.norm(off[:2])
            if n > cfg.max_reach:
                off *= cfg.max_reach / n
            out[i, :2] = hip[:2] + off[:2]
            out[i, 2] = self.ground_z - cfg.touchdown_depth
        return out

    def targets(self, state: RobotState, gait: Gait, t: float, command: np.ndarray):
        """Desired (pos (4, 3), vel (4, 3)) of the feet in swing, world (stance rows are the
        current foot state)."""
        stance = gait.contact(t)
        if self.liftoff is None:
            self.reset(state)
        lifted = self.was_stance & ~stance
        self.liftoff[lifted] = state.foot_pos[lifted]
        self.was_stance = stance.copy()
        s = gait.swing_progress(t)
        pf = self.footholds(state, gait, t, command)
        pos = state.foot_pos.copy()
        vel = state.foot_vel.copy()
        ts = gait.swing_time
        for i in np.flatnonzero(~stance):
            p0 = self.liftoff[i]
            b, db = smoothstep(s[i])
            pos[i, :2] = p0[:2] + (pf[i, :2] - p0[:2]) * b
            vel[i, :2] = (pf[i, :2] - p0[:2]) * db / ts
            apex = max(p0[2], self.ground_z) + self.cfg.height
            if s[i] < 0.5:
                b, db = smoothstep(2 * s[i])
                pos[i, 2] = p0[2] + (apex - p0[2]) * b
                vel[i, 2] = (apex - p0[2]) * db * 2 / ts
            else:
                b, db = smoothstep(2 * s[i] - 1)
                pos[i, 2] = apex + (pf[i, 2] - apex) * b
                vel[i, 2] = (pf[i, 2] - apex) * db * 2 / ts
        return pos, vel

    def forces(self, state: RobotState, pos_des: np.ndarray, vel_des: np.ndarray) -> np.ndarray:
        """(4, 3) Cartesian PD forces on the feet, world."""
        kp = np.asarray(self.cfg.kp)
        kd = np.asarray(self.cfg.kd)
        return kp * (pos_des - state.foot_pos) + kd * (vel_des - state.foot_vel)
