"""Closed loop in plain MuJoCo on the training model, with ground-truth state, and the log.

Rates: physics 500 Hz (the scene's timestep 0.002 s); controller, MPC and log 100 Hz
(``decimation`` = 5 physics steps per control step, the MIMOC policy rate). The torque computed at
a control step is held (zero-order hold) over its 5 physics steps, so the log's torque is exactly
what the physics received: row k holds the state at the start of control step k and the torque
applied from there to row k + 1.

Falls: base height below ``fall_height`` x the nominal COM height, |roll| or |pitch| above
``fall_tilt``, or a body outside ``allowed_contact_bodies`` touching the ground. A fall is counted,
the robot is reset to the default standing pose and a new episode starts (``episode`` in the log).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from threadpoolctl import threadpool_limits

from legged_lab.robots import RobotCfg
from legged_lab.sim.scene import SceneCfg, build_model, default_qpos

from .commands import CommandSchedule
from .controller import ControllerCfg, ReferenceController
from .fields import FIELDS
from .gait import Gait


@dataclass
class RolloutCfg:
    duration: float = 20.0
    """Simulated time, s."""
    decimation: int = 5
    """Physics steps per control step."""
    fall_height: float = 0.5
    fall_tilt: float = 1.0
    """rad."""
    settle: float = 0.5
    """Time after start or reset excluded from the baseline's tracking error, s."""


class Rollout:
    def __init__(self, robot: RobotCfg, gait: Gait, ctrl_cfg: ControllerCfg | None = None, cfg: RolloutCfg | None = None,
                 timestep: float = 0.002):
        self.robot = robot
        self.cfg = cfg or RolloutCfg()
        self.model = build_model(robot, SceneCfg(timestep=timestep))
        self.data = mujoco.MjData(self.model)
        self.ctrl = ReferenceController(self.model, robot, gait, ctrl_cfg, control_dt=timestep * self.cfg.decimation)
        self.gait = gait
        self.control_dt = timestep * self.cfg.decimation
        self.allowed = {self.model.body(b).id for b in robot.allowed_contact_bodies}

    def reset(self):
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = default_qpos(self.model, self.robot)
        mujoco.mj_forward(self.model, self.data)
        self.ctrl.reset(self.data)

    def fallen(self, s) -> bool:
        return bool(
            s.com_pos[2] < self.cfg.fall_height * self.ctrl.com_height
            or abs(s.base_rpy[0]) > self.cfg.fall_tilt
            or abs(s.base_rpy[1]) > self.cfg.fall_tilt
            or self.ctrl.kin.body_contacts(self.data, self.allowed)
        )

    def run(self, commands: CommandSchedule, progress=None) -> dict[str, np.ndarray]:
        """Log (dict of arrays, ``FIELDS``) of ``duration`` s; ``progress`` is called with the
        number of control steps done since the last call."""
        # The QPs' matrices are small (at most 156 x 120): multithreaded BLAS only adds
        # synchronization, which made each MPC solve 15x slower (30 ms) on a loaded 2-core machine.
        with threadpool_limits(limits=1, user_api="blas"):
            return self._run(commands, progress)

    def _run(self, commands: CommandSchedule, progress=None) -> dict[str, np.ndarray]:
        n = int(round(self.cfg.duration / self.control_dt))
        log = {k: np.zeros((n,) + shape, dtype=bool if k in ("foot_contact", "contact_plan") else (np.int64 if k == "episode" else np.float64))
               for k, (shape, _) in FIELDS.items()}
        self.reset()
        episode, t_episode = 0, 0.0
        falls = 0
        for k in range(n):
            t = k * self.control_dt
            s = self.ctrl.kin.read(self.data)
            cmd = commands(t)
            tau, info = self.ctrl.compute(s, t_episode, cmd)
            log["time"][k] = t
            log["episode"][k] = episode
            log["joint_pos"][k] = s.joint_pos
            log["joint_vel"][k] = s.joint_vel
            log["joint_torque"][k] = tau
            log["base_pos"][k] = s.base_pos
            log["base_quat"][k] = s.base_quat
            log["base_lin_vel_b"][k] = s.base_lin_vel_b
            log["base_rpy"][k] = s.base_rpy
            log["base_ang_vel_b"][k] = s.base_ang_vel_b
            log["foot_pos"][k] = s.foot_pos
            log["foot_pos_b"][k] = (s.foot_pos - s.base_pos) @ s.base_rot
            log["foot_vel"][k] = s.foot_vel
            log["foot_contact"][k] = s.foot_contact
            log["contact_plan"][k] = info["contact_plan"]
            log["phase"][k] = self.gait.phase(t_episode)
            log["leg_phase"][k] = self.gait.leg_phase(t_episode)
            log["command"][k] = cmd
            log["grf"][k] = info["grf"]
            log["qpos"][k] = self.data.qpos
            log["qvel"][k] = self.data.qvel
            self.data.ctrl[:] = tau
            for _ in range(self.cfg.decimation):
                mujoco.mj_step(self.model, self.data)
            t_episode += self.control_dt
            if self.fallen(self.ctrl.kin.read(self.data)) and k + 1 < n:
                falls += 1
                episode += 1
                t_episode = 0.0
                self.reset()
            if progress is not None:
                progress(1)
        self.falls = falls
        return log


def baseline_report(log: dict[str, np.ndarray], settle: float = 0.5, torque_limit: np.ndarray | None = None) -> dict:
    """Velocity-tracking RMS error (after ``settle`` s of each episode), torque RMS and peak, falls."""
    t = log["time"]
    ep = log["episode"]
    _, first = np.unique(ep, return_index=True)  # episodes are consecutive, numbered from 0
    start = t[first][ep]
    keep = (t - start) >= settle
    err = log["base_lin_vel_b"][:, :2] - log["command"][:, :2]
    err_yaw = log["base_ang_vel_b"][:, 2] - log["command"][:, 2]
    tau = log["joint_torque"]

    def rms(x: np.ndarray) -> float | None:
        # None (JSON null), not NaN, when no step is past the settle time (a log shorter than it).
        return float(np.sqrt(np.mean(x**2))) if x.size else None

    rep = {
        "duration_s": round(float(t[-1] + (t[1] - t[0])) if len(t) > 1 else 0.0, 6),
        "falls": int(ep[-1]),
        "tracked_steps": int(keep.sum()),
        "vx_rms_error": rms(err[keep, 0]),
        "vy_rms_error": rms(err[keep, 1]),
        "yaw_rate_rms_error": rms(err_yaw[keep]),
        "torque_rms": float(np.sqrt(np.mean(tau**2))),
        "torque_peak": float(np.abs(tau).max()),
        "torque_rms_per_joint": np.sqrt(np.mean(tau**2, axis=0)).round(3).tolist(),
    }
    if torque_limit is not None:
        rep["torque_saturation_fraction"] = float(np.mean(np.abs(tau) >= np.asarray(torque_limit) - 1e-6))
    return rep
