"""The joint actuator that training, play and calibration all run: delay, PD, backlash,
encoder offset, gain scale, torque limits (constant and torque-speed), motor strength and a
discovered torque correction (``legged_lab.effects.correction``), which acts on the joint besides
the motor and so is not part of the motor torque ``tau``.

Coulomb friction, viscous damping and armature are not here: they are joint properties of the
MuJoCo model (``frictionloss``, ``damping``, ``armature``), set per world by the simulation,
so MuJoCo's solver handles stiction exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from legged_lab.actuators.backlash import backlash_pd
from legged_lab.actuators.dc_motor import clip_torque, torque_speed_limit
from legged_lab.actuators.delay import DelayBuffer
from legged_lab.effects.correction import correction_features


@dataclass
class ActuatorCfg:
    """Actuator settings shared by all joints of a robot; per-joint gains and limits come from the robot."""

    type: str = "dc_motor"
    """"ideal_pd" (constant torque limit) or "dc_motor" (also the torque-speed line)."""
    max_delay_steps: int = 0
    """Capacity of the command delay, physics steps."""
    delay_steps: tuple[int, int] = (0, 0)
    """Range the per-world delay is drawn from at reset, physics steps (inclusive)."""
    motor_strength: tuple[float, float] = (1.0, 1.0)
    """Range of delivered over commanded torque, drawn per world and joint at reset."""
    no_load_speed_scale: float = 1.5
    """For "dc_motor": no-load speed as a multiple of the robot's joint velocity limit (the
    velocity limit is where the motor still gives a third of its stall torque at 1.5)."""


PARAMS = ("kp_scale", "kd_scale", "torque_limit", "stall_torque", "no_load_speed", "motor_strength",
          "encoder_offset", "backlash")


class JointActuator:
    """Batched actuator over (num_worlds, num_joints).

    Per-world parameters are tensors in ``self.params`` (each (num_worlds, num_joints)), so
    randomization and calibration change them in place and a captured graph sees the change.
    """

    def __init__(self, num_worlds: int, num_joints: int, device, kp, kd, torque_limit,
                 no_load_speed=math.inf, max_delay_steps: int = 0):
        self.num_worlds, self.num_joints, self.device = num_worlds, num_joints, torch.device(device)
        full = lambda v: torch.as_tensor(v, dtype=torch.float32, device=self.device).expand(num_worlds, num_joints).clone()
        self.kp_default, self.kd_default = full(kp), full(kd)
        self.params: dict[str, torch.Tensor] = {
            "kp_scale": full(1.0), "kd_scale": full(1.0), "torque_limit": full(torque_limit),
            "stall_torque": full(torque_limit), "no_load_speed": full(no_load_speed),
            "motor_strength": full(1.0), "encoder_offset": full(0.0), "backlash": full(0.0),
            # Gear-play state (see backlash.py), updated in place by compute: the slack
            # q_motor - q_joint (rad), its rate (rad/s; the encoder reads qd + rate), and the
            # physics step it integrates over (s; apply_actuator_effects sets the sim's).
            "backlash_slack": full(0.0), "backlash_slack_rate": full(0.0), "backlash_dt": full(0.002),
        }
        # command layout: q_target, qd_target, tau_ff, kp, kd, each (num_worlds, num_joints)
        self.command = torch.zeros(num_worlds, 5 * num_joints, device=self.device)
        self.command[:, 3 * num_joints : 4 * num_joints] = self.kp_default
        self.command[:, 4 * num_joints :] = self.kd_default
        self.delay = DelayBuffer(num_worlds, 5 * num_joints, max_delay_steps, self.device)
        self.delay.reset(torch.ones(num_worlds, dtype=torch.bool, device=self.device), self.command)
        self.tau = torch.zeros(num_worlds, num_joints, device=self.device)
        """The motor's torque (what a joint torque sensor reads), N·m."""
        self.joint_torque = torch.zeros(num_worlds, num_joints, device=self.device)
        """Motor torque plus the discovered torque correction: what ``compute`` returns, N·m."""
        self.correction: tuple[torch.Tensor, torch.Tensor] | None = None
        self.q_measured = torch.zeros(num_worlds, num_joints, device=self.device)

    # -- commands ---------------------------------------------------------------------------
    def set_command(self, q_target, qd_target=None, tau_ff=None, kp=None, kd=None) -> None:
        """Store the driver command that holds until the next one; tensors (num_worlds, num_joints)."""
        n = self.num_joints
        self.command[:, :n].copy_(q_target)
        for i, value in ((1, qd_target), (2, tau_ff), (3, kp), (4, kd)):
            if value is not None:
                self.command[:, i * n : (i + 1) * n].copy_(value)

    def set_joint_delay(self, steps: torch.Tensor) -> None:
        """Per-world, per-joint command delay in physics steps, (num_worlds, num_joints); the
        whole command of a joint (targets, feedforward, gains) lags together."""
        steps = torch.as_tensor(steps, device=self.device).long().expand(self.num_worlds, self.num_joints)
        self.delay.set_channel_delay(steps.repeat(1, 5))

    def set_torque_correction(self, coef: torch.Tensor | None, q_ref: torch.Tensor | None) -> None:
        """A discovered joint torque (``legged_lab.effects.correction``) added to the motor's:
        ``coef`` (num_joints | num_worlds x num_joints, N_TERMS) coefficients, ``q_ref`` (rad) the
        pose of its position term; None removes it. Whether it is set is fixed before a capture."""
        if coef is None:
            self.correction = None
            return
        W, J = self.num_worlds, self.num_joints
        coef = torch.as_tensor(coef, dtype=torch.float32, device=self.device).expand(W, J, -1)
        q_ref = torch.as_tensor(q_ref, dtype=torch.float32, device=self.device).expand(W, J)
        if self.correction is not None and self.correction[0].shape == coef.shape:
            self.correction[0].copy_(coef)
            self.correction[1].copy_(q_ref)
        else:
            self.correction = (coef.clone(), q_ref.clone())

    def reset(self, mask: torch.Tensor) -> None:
        """Worlds in ``mask`` forget their command history (the current command fills it)."""
        self.delay.reset(mask, self.command)

    # -- the physics-rate law -----------------------------------------------------------------
    def measure(self, q: torch.Tensor) -> torch.Tensor:
        """Joint angle as the driver's encoder reads it before backlash: ``q + encoder_offset``."""
        return q + self.params["encoder_offset"]

    def compute(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        """Torque applied this physics step, (num_worlds, num_joints), N·m; also kept in ``self.tau``."""
        n, p = self.num_joints, self.params
        self.delay.push(self.command)
        cmd = self.delay.read()
        q_target, qd_target, tau_ff = cmd[:, :n], cmd[:, n : 2 * n], cmd[:, 2 * n : 3 * n]
        kp = cmd[:, 3 * n : 4 * n] * p["kp_scale"]
        kd = cmd[:, 4 * n :] * p["kd_scale"]
        tau, q_motor, qd_motor = backlash_pd(self.measure(q), qd, q_target, qd_target, tau_ff, kp, kd,
                                             p["backlash"], p["backlash_slack"], p["backlash_dt"])
        p["backlash_slack_rate"].copy_(qd_motor - qd)
        limit = torch.minimum(p["torque_limit"], torque_speed_limit(qd, p["stall_torque"], p["no_load_speed"]))
        self.tau.copy_(p["motor_strength"] * clip_torque(tau, limit))
        self.q_measured.copy_(q_motor)
        if self.correction is None:
            return self.tau
        coef, q_ref = self.correction
        features = correction_features(q - q_ref, qd, self.tau)  # (W, J, N_TERMS)
        self.joint_torque.copy_(self.tau + (features * coef).sum(-1))
        return self.joint_torque
