"""Hidden physics effects, as the synthetic generator applies them: the independent oracle's own
implementation of the effect table and the driver law (see the package docstring).

One class per effect type of the calibrator contract (``docs/formats/calibration.md``).  Every
parameter is the effect's *absolute* value in SI units, in exactly the contract's json form::

    {"type": "coulomb_friction", "joints": ["FR_calf_joint"], "params": {"FR_calf_joint": 0.9}}

An effect acts at one or more of three places:

- ``edit_spec(spec)``: the model before compiling (payload adds a body);
- ``edit_model(model, robot)``: compiled-model parameters (friction, damping, armature, foot mu);
- ``edit_driver(params, robot)``: the motor driver (``DriverParams``): backlash, encoder offset,
  motor strength, torque-speed limit, latency, PD gain scale;
- ``joint_torque(q, qd)``: a torque on the joint besides the motor's, which the effort sensor does
  not see: the concealed physics outside the contract's table (``CONCEALED_TYPES``: quadratic
  drag, a cable spring, cogging, load-dependent gear friction), which the calibrator has to find without a name for it.

The driver math itself is in the small functions below (``measured_position``, ``backlash_step``,
``scale_gains``, ``pd_torque``, ``motor_strength``, ``torque_speed_clip``); ``generate.py`` calls them
every physics step.  Sign conventions: a joint angle, velocity or torque is positive about the joint's axis as
written in ``go1.xml`` (right-hand rule); ``effort`` is the torque the motor applies to the joint.

Effects never share code with ``legged_lab.actuators`` / ``legged_lab.effects`` / ``legged_lab.sim`` /
the calibrator: keep it so (``tests/calibrate/test_oracle.py`` checks it, and checks that the same
inputs give the library's torques and effect values).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import mujoco
import numpy as np

from .model import JOINT_NAMES, SynthRobot

# ---------------------------------------------------------------------------------------------
# Driver parameters and driver math
# ---------------------------------------------------------------------------------------------


@dataclass
class DriverParams:
    """Per-joint motor-driver truth, arrays of shape (J,) in ``JOINT_NAMES`` order.

    - ``encoder_offset`` rad: measured = true + offset;
    - ``strength``: delivered / commanded torque;
    - ``stall_torque`` N·m and ``no_load_speed`` rad/s of the torque-speed limit (inf: none);
    - ``latency`` s from a command being sent to the driver acting on it;
    - ``backlash`` rad: full width of the gear dead band (0: none);
    - ``kp_ratio``, ``kd_ratio``: effective over commanded PD gains (scalars, all joints).
    """

    encoder_offset: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINT_NAMES)))
    strength: np.ndarray = field(default_factory=lambda: np.ones(len(JOINT_NAMES)))
    stall_torque: np.ndarray = field(default_factory=lambda: np.full(len(JOINT_NAMES), np.inf))
    no_load_speed: np.ndarray = field(default_factory=lambda: np.full(len(JOINT_NAMES), np.inf))
    latency: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINT_NAMES)))
    backlash: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINT_NAMES)))
    kp_ratio: float = 1.0
    kd_ratio: float = 1.0


def measured_position(q_motor: np.ndarray, encoder_offset: np.ndarray) -> np.ndarray:
    """Encoder reading (J,) rad of the motor-side angle ``q_motor`` (J,) rad: true + offset."""
    return q_motor + encoder_offset


def backlash_step(s, tau0, kp, kd, width, dt):
    """One physics step of the backlash play (see ``Backlash``); all arrays (J,).

    ``s`` rad: slack at the step's start; ``tau0`` N·m: the PD torque with the slack ``s`` and
    ``sdot = 0``; ``kp`` N·m/rad, ``kd`` N·m·s/rad: effective gains; ``width`` rad: full dead band
    (0: no backlash, always engaged); ``dt`` s.

    Returns ``(engaged, sdot, s_next)``: bool (J,) whether the gear transmits ``tau0`` this step,
    the slack rate (J,) rad/s at the step's start (0 when engaged), and the slack (J,) rad after the
    step.  While free, ``ds/dt = (A - kp s) / kd`` with ``A = tau0 + kp s`` frozen over the step is
    integrated exactly and clamped to ±width/2.
    """
    half = 0.5 * width
    engaged = ((s >= half) & (tau0 >= 0.0)) | ((s <= -half) & (tau0 <= 0.0))
    if engaged.all():
        return engaged, np.zeros_like(s), s
    if np.any(kd[~engaged] <= 0.0):
        raise ValueError("backlash needs kd > 0 on its joints")
    kd_safe = np.where(engaged, 1.0, kd)
    sdot = np.where(engaged, 0.0, tau0 / kd_safe)
    kp_safe = np.where(kp > 0.0, kp, 1.0)
    s_inf = (tau0 + kp * s) / kp_safe  # where the free slack would settle (kp > 0)
    decay = np.exp(-kp * dt / kd_safe)
    free_next = np.where(kp > 0.0, s_inf + (s - s_inf) * decay, s + dt * sdot)
    s_next = np.where(engaged, s, np.clip(free_next, -half, half))
    return engaged, sdot, s_next


def scale_gains(kp: np.ndarray, kd: np.ndarray, kp_ratio: float, kd_ratio: float):
    """Effective gains the driver really applies: (ratio × commanded kp, ratio × commanded kd)."""
    return kp * kp_ratio, kd * kd_ratio


def motor_strength(tau_commanded: np.ndarray, strength: np.ndarray) -> np.ndarray:
    """Torque (J,) N·m the motor delivers for the driver's torque command: ``strength × commanded``."""
    return tau_commanded * strength


def torque_speed_clip(
    tau: np.ndarray, qd: np.ndarray, stall_torque: np.ndarray, no_load_speed: np.ndarray
) -> np.ndarray:
    """Clip delivered torque (J,) N·m to ``stall_torque * (1 - |qd| / no_load_speed)``, floored at 0.

    ``qd`` (J,) rad/s is the motor-side joint velocity.  The limit is symmetric in the torque's
    sign, exactly as the contract writes it (no separate braking quadrant).  Joints with infinite
    ``stall_torque`` are unlimited here.
    """
    limit = stall_torque * np.maximum(1.0 - np.abs(qd) / no_load_speed, 0.0)
    return np.clip(tau, -limit, limit)


def pd_torque(q_cmd, qd_cmd, tau_ff, kp, kd, q_meas, qd_meas, torque_limit):
    """The driver's control law (``recording.md``, ``control = joint_pd``), all arrays (J,).

    ``tau = kp*(q_cmd - q_meas) + kd*(qd_cmd - qd_meas) + tau_ff``, clipped to ± ``torque_limit``.
    """
    tau = kp * (q_cmd - q_meas) + kd * (qd_cmd - qd_meas) + tau_ff
    return np.clip(tau, -torque_limit, torque_limit)


# ---------------------------------------------------------------------------------------------
# Effect classes
# ---------------------------------------------------------------------------------------------


class Effect:
    """A hidden effect with the contract's ``type``, ``joints`` and absolute ``params``."""

    type: ClassVar[str] = ""
    #: True where ``joints`` names the affected joints and ``params`` is ``{joint: value}``.
    per_joint: ClassVar[bool] = True

    def __init__(self, joints: list[str], params: dict[str, Any]):
        self.joints = list(joints)
        self.params = params
        self.validate()

    # -- contract form ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The contract's json form, ``{"type", "joints", "params"}`` (plain python types)."""
        return {"type": self.type, "joints": list(self.joints), "params": _plain(self.params)}

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.to_dict()})"

    def validate(self) -> None:
        for j in self.joints:
            if j not in JOINT_NAMES:
                raise ValueError(f"{self.type}: unknown joint {j!r}")
        if self.per_joint:
            if not self.joints:
                raise ValueError(f"{self.type}: needs at least one joint")
            if set(self.params) != set(self.joints):
                raise ValueError(
                    f"{self.type}: params keys {sorted(self.params)} != joints {sorted(self.joints)}"
                )

    def joint_indices(self) -> list[int]:
        """Indices into ``JOINT_NAMES`` of the affected joints (all joints when ``joints`` is [])."""
        names = self.joints or list(JOINT_NAMES)
        return [JOINT_NAMES.index(j) for j in names]

    # -- hooks (no-ops by default) -------------------------------------------------------------
    def edit_spec(self, spec: mujoco.MjSpec) -> None:
        """Change the model before compiling."""

    def edit_model(self, model: mujoco.MjModel, robot: SynthRobot) -> None:
        """Change compiled-model parameters."""

    def edit_driver(self, params: DriverParams, robot: SynthRobot) -> None:
        """Change the motor driver's truth."""

    def joint_torque(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray | None:
        """Torque (J,) N·m this effect applies to the joints at true angle ``q`` (J,) rad and
        velocity ``qd`` (J,) rad/s, with the motor delivering ``tau`` (J,) N·m, besides the motor's
        (not seen by the effort sensor); None: none."""
        return None


def _plain(x):
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_plain(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x


def _positive(name: str, value: float, allow_zero: bool = True) -> float:
    v = float(value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{name} must be {'>=' if allow_zero else '>'} 0, got {value!r}")
    return v


class CoulombFriction(Effect):
    """Dry joint friction: sets MuJoCo ``frictionloss`` of each joint to ``params[joint]`` N·m.

    Nominal Go1: 0.2 N·m on every joint.
    """

    type = "coulomb_friction"

    def validate(self):
        super().validate()
        for j, v in self.params.items():
            _positive(f"{self.type}[{j}]", v)

    def edit_model(self, model, robot):
        for i in self.joint_indices():
            model.dof_frictionloss[robot.dof_adr[i]] = float(self.params[JOINT_NAMES[i]])


class ViscousDamping(Effect):
    """Viscous joint damping: sets MuJoCo joint ``damping`` to ``params[joint]`` N·m·s/rad.

    Nominal Go1: 1 on abduction (``*_hip_joint``), 2 on thigh and knee.
    """

    type = "viscous_damping"

    def validate(self):
        super().validate()
        for j, v in self.params.items():
            _positive(f"{self.type}[{j}]", v)

    def edit_model(self, model, robot):
        for i in self.joint_indices():
            model.dof_damping[robot.dof_adr[i]] = float(self.params[JOINT_NAMES[i]])


class Armature(Effect):
    """Reflected rotor inertia: sets MuJoCo ``armature`` to ``params[joint]`` kg·m² (nominal 0.01)."""

    type = "armature"

    def validate(self):
        super().validate()
        for j, v in self.params.items():
            _positive(f"{self.type}[{j}]", v)

    def edit_model(self, model, robot):
        for i in self.joint_indices():
            model.dof_armature[robot.dof_adr[i]] = float(self.params[JOINT_NAMES[i]])


class Backlash(Effect):
    """Gear backlash: a dead band of full width ``b = params[joint]`` rad between motor and joint.

    Model: a massless motor side with a play of ±b/2 (the rotor's inertia stays lumped on the
    joint as its ``armature``).  The slack ``s = q_motor - q_joint`` is a state in [-b/2, +b/2]:

    - the encoder sits on the motor (as on the Go1, before the gearbox), so the driver's PD, the
      recorded ``position`` and ``velocity`` are the motor side: ``q + s + offset``, ``qd + sdot``;
    - *engaged*: ``s = +b/2`` with the driver's torque >= 0, or ``s = -b/2`` with it <= 0.  The
      gear transmits the motor torque to the joint and ``sdot = 0``;
    - *free* otherwise: the gear transmits nothing (joint torque and recorded effort 0) and the
      massless motor moves so that its torque stays zero:
      ``kp (q_cmd - q - s - offset) + kd (qd_cmd - qd - sdot) + tau_ff = 0``, i.e.
      ``sdot = tau0 / kd`` with ``tau0`` the PD torque at ``sdot = 0``, a first-order lag of time
      constant ``kd / kp`` that ends when the slack reaches the other side.

    So under a steady torque the slack rests at +b/2 (positive torque) or -b/2 (negative), and a
    torque reversal moves the measured angle by ``b`` relative to the joint while the joint is
    not driven.  Per step (``backlash_step``) the slack advances with the exact solution of that
    linear ODE over the physics step, clamped to the band.  Needs kd > 0 (kd = 0 would make the
    traverse instantaneous).
    """

    type = "backlash"

    def validate(self):
        super().validate()
        for j, v in self.params.items():
            _positive(f"{self.type}[{j}]", v, allow_zero=False)

    def edit_driver(self, params, robot):
        for i in self.joint_indices():
            params.backlash[i] = float(self.params[JOINT_NAMES[i]])


class EncoderOffset(Effect):
    """Encoder zero error: measured = true + ``params[joint]`` rad.

    The driver's PD uses the measured angle (it cannot know better), so at steady state the
    *measured* angle tracks the command and the true joint sits ``offset`` away from it.
    """

    type = "encoder_offset"

    def validate(self):
        super().validate()
        for j, v in self.params.items():
            if not math.isfinite(float(v)):
                raise ValueError(f"{self.type}[{j}] must be finite")

    def edit_driver(self, params, robot):
        for i in self.joint_indices():
            params.encoder_offset[i] = float(self.params[JOINT_NAMES[i]])


class MotorStrength(Effect):
    """Delivered over commanded torque ratio ``params[joint]``.

    The driver clips its command to the nominal limit, then the motor delivers ``ratio ×`` that.
    The recorded effort is the delivered torque (what a current sensor reports).  Where the ratio
    exceeds 1 the actuator's ctrlrange is widened so MuJoCo does not clip the stronger motor.
    """

    type = "motor_strength"

    def validate(self):
        super().validate()
        for j, v in self.params.items():
            _positive(f"{self.type}[{j}]", v, allow_zero=False)

    def edit_driver(self, params, robot):
        for i in self.joint_indices():
            params.strength[i] = float(self.params[JOINT_NAMES[i]])

    def edit_model(self, model, robot):
        for i in self.joint_indices():
            r = max(1.0, float(self.params[JOINT_NAMES[i]]))
            model.actuator_ctrlrange[i] = [-robot.torque_limit[i] * r, robot.torque_limit[i] * r]


class TorqueSpeedLimit(Effect):
    """Back-EMF limit ``|tau| <= stall_torque * (1 - |qd| / no_load_speed)`` (clipped at >= 0).

    ``params[joint] = {"stall_torque": N·m, "no_load_speed": rad/s}``; ``qd`` is the motor-side
    joint velocity.  Applied to the delivered torque, after motor strength.
    """

    type = "torque_speed_limit"

    def validate(self):
        super().validate()
        for j, v in self.params.items():
            if set(v) != {"stall_torque", "no_load_speed"}:
                raise ValueError(f"{self.type}[{j}] needs stall_torque and no_load_speed")
            _positive(f"{self.type}[{j}].stall_torque", v["stall_torque"], allow_zero=False)
            _positive(f"{self.type}[{j}].no_load_speed", v["no_load_speed"], allow_zero=False)

    def edit_driver(self, params, robot):
        for i in self.joint_indices():
            v = self.params[JOINT_NAMES[i]]
            params.stall_torque[i] = float(v["stall_torque"])
            params.no_load_speed[i] = float(v["no_load_speed"])


class ActuatorLatency(Effect):
    """The driver acts on each command ``params["latency"]`` s after it was sent.

    ``joints`` lists the affected joints, or ``[]`` for all.  A command acts from the first physics
    step at or after ``t_sent + latency`` until the next command acts (the driver holds it).
    """

    type = "actuator_latency"
    per_joint = False

    def validate(self):
        super().validate()
        if set(self.params) != {"latency"}:
            raise ValueError(f"{self.type}: params must be {{'latency': s}}")
        _positive(f"{self.type}.latency", self.params["latency"])

    def edit_driver(self, params, robot):
        for i in self.joint_indices():
            params.latency[i] = float(self.params["latency"])


class PdGainScale(Effect):
    """Effective over commanded PD gains: ``kp_eff = kp_ratio × kp``, ``kd_eff = kd_ratio × kd``.

    ``joints`` is ``[]`` (all joints); ``params = {"kp": ratio, "kd": ratio}``.  The feedforward
    torque ``tau_ff`` is not scaled (contrast with motor strength, which scales everything).
    """

    type = "pd_gain_scale"
    per_joint = False

    def validate(self):
        super().validate()
        if self.joints:
            raise ValueError(f"{self.type}: joints must be []")
        if set(self.params) != {"kp", "kd"}:
            raise ValueError(f"{self.type}: params must be {{'kp', 'kd'}}")
        _positive(f"{self.type}.kp", self.params["kp"], allow_zero=False)
        _positive(f"{self.type}.kd", self.params["kd"], allow_zero=False)

    def edit_driver(self, params, robot):
        params.kp_ratio = float(self.params["kp"])
        params.kd_ratio = float(self.params["kd"])


class Payload(Effect):
    """Extra mass ``params["mass"]`` kg rigidly fixed to the trunk, COM at ``params["com"]`` (m, base frame).

    Implemented as a child body of the trunk without joints or geoms, at the COM, with the inertia
    of a uniform solid sphere of radius 0.05 m (``2/5 m r²`` about each axis).  ``joints`` is [].
    """

    type = "payload"
    per_joint = False
    RADIUS = 0.05  # m

    def validate(self):
        super().validate()
        if self.joints:
            raise ValueError(f"{self.type}: joints must be []")
        if set(self.params) != {"mass", "com"}:
            raise ValueError(f"{self.type}: params must be {{'mass', 'com'}}")
        _positive(f"{self.type}.mass", self.params["mass"], allow_zero=False)
        if len(self.params["com"]) != 3:
            raise ValueError(f"{self.type}.com must have 3 entries")

    def edit_spec(self, spec):
        m = float(self.params["mass"])
        body = spec.body("trunk").add_body(name="payload", pos=[float(c) for c in self.params["com"]])
        body.mass = m
        body.ipos = [0.0, 0.0, 0.0]
        body.inertia = [0.4 * m * self.RADIUS**2] * 3
        body.explicitinertial = True


class FootFriction(Effect):
    """Sliding friction coefficient ``params["mu"]`` of all four foot geoms (nominal 0.8).

    The feet have contact priority 1, so their friction is the contact's friction with the floor.
    Torsional and rolling coefficients stay as shipped (0.02, 0.01).  ``joints`` is [].
    """

    type = "foot_friction"
    per_joint = False

    def validate(self):
        super().validate()
        if self.joints:
            raise ValueError(f"{self.type}: joints must be []")
        if set(self.params) != {"mu"}:
            raise ValueError(f"{self.type}: params must be {{'mu'}}")
        _positive(f"{self.type}.mu", self.params["mu"], allow_zero=False)

    def edit_model(self, model, robot):
        model.geom_friction[robot.foot_geoms, 0] = float(self.params["mu"])


# ---------------------------------------------------------------------------------------------
# Concealed physics outside the contract's table (the open-world benchmark)
# ---------------------------------------------------------------------------------------------


class _JointTorqueEffect(Effect):
    """A per-joint torque law on the joint besides the motor; ``params[joint]`` is a dict with the
    keys ``KEYS``."""

    KEYS: ClassVar[tuple[str, ...]] = ()

    def validate(self):
        super().validate()
        for j, p in self.params.items():
            if not isinstance(p, dict) or set(p) != set(self.KEYS):
                raise ValueError(f"{self.type}.{j}: params must be {{{', '.join(self.KEYS)}}}")
            for k, v in p.items():
                if not math.isfinite(float(v)):
                    raise ValueError(f"{self.type}.{j}.{k} must be finite, got {v!r}")

    def joint_torque(self, q, qd, tau):
        out = np.zeros(len(JOINT_NAMES))
        for j, i in zip(self.joints, self.joint_indices()):
            out[i] = self.law(self.params[j], q[i], qd[i], tau[i])
        return out

    def law(self, p: dict, q: float, qd: float, tau: float) -> float:
        """The joint torque (N·m) at angle ``q`` (rad), speed ``qd`` (rad/s) and motor torque ``tau`` (N·m)."""
        raise TypeError(f"{type(self).__name__} must define its torque law")


class VelocitySquaredDrag(_JointTorqueEffect):
    """Drag that grows with the square of the joint speed (an oil-filled gearbox or a seal):
    ``-drag * qd * |qd|``, ``drag`` N·m·s²/rad²."""

    type = "velocity_squared_drag"
    KEYS = ("drag",)

    def law(self, p, q, qd, tau):
        return -float(p["drag"]) * qd * abs(qd)


class CableSpring(_JointTorqueEffect):
    """A cable or hose across the joint that pulls it towards ``rest_angle`` (rad) with
    ``stiffness`` (N·m/rad): ``-stiffness * (q - rest_angle)``."""

    type = "cable_spring"
    KEYS = ("stiffness", "rest_angle")

    def law(self, p, q, qd, tau):
        return -float(p["stiffness"]) * (q - float(p["rest_angle"]))


class CoggingTorque(_JointTorqueEffect):
    """Cogging of the motor's magnets, periodic in the joint angle: ``-amplitude * sin(2 pi q /
    period)``, ``amplitude`` N·m, ``period`` rad (joint side)."""

    type = "cogging_torque"
    KEYS = ("amplitude", "period")

    def law(self, p, q, qd, tau):
        return -float(p["amplitude"]) * math.sin(2.0 * math.pi * q / float(p["period"]))


class LoadFriction(_JointTorqueEffect):
    """Gear friction that grows with the transmitted load (a worm or planetary stage's efficiency
    loss): ``-coefficient * |tau| * sign(qd)``, ``coefficient`` a ratio of the motor torque."""

    type = "load_friction"
    KEYS = ("coefficient",)

    def law(self, p, q, qd, tau):
        return -float(p["coefficient"]) * abs(tau) * float(np.sign(qd))


def external_joint_torque(effects, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Sum (J,) N·m of the effects' ``joint_torque`` at the true joint state and motor torque."""
    out = np.zeros(len(JOINT_NAMES))
    for e in effects:
        t = e.joint_torque(q, qd, tau)
        if t is not None:
            out += t
    return out


CONCEALED_TYPES: dict[str, type[Effect]] = {
    cls.type: cls for cls in (VelocitySquaredDrag, CableSpring, CoggingTorque, LoadFriction)
}
"""Physics outside the calibrator's table: the calibrator has no effect type of these names."""


EFFECT_TYPES: dict[str, type[Effect]] = {
    cls.type: cls
    for cls in (
        CoulombFriction,
        ViscousDamping,
        Armature,
        Backlash,
        EncoderOffset,
        MotorStrength,
        TorqueSpeedLimit,
        ActuatorLatency,
        PdGainScale,
        Payload,
        FootFriction,
    )
}


def effect_from_dict(d: dict[str, Any]) -> Effect:
    """Build an effect from its contract json form ``{"type", "joints", "params"}``."""
    try:
        cls = {**EFFECT_TYPES, **CONCEALED_TYPES}[d["type"]]
    except KeyError as e:
        raise ValueError(f"unknown effect type {d.get('type')!r}; known: "
                         f"{sorted(EFFECT_TYPES) + sorted(CONCEALED_TYPES)}") from e
    return cls(list(d.get("joints", [])), dict(d["params"]))


def driver_params(effects, robot: SynthRobot) -> DriverParams:
    """The driver truth after applying every effect's ``edit_driver`` in order."""
    p = DriverParams()
    for eff in effects:
        eff.edit_driver(p, robot)
    return p
