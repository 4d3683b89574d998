"""The synthetic benchmark: named cases, each a robot with known hidden effects.

A ``SynthCase`` says which setup, which hidden effects (exactly the ``effects`` entries of the
calibrator contract: ``{"type", "joints", "params"}``, absolute values, SI units), how the robot is
excited, how noisy its sensors are, how its clock is offset, and its seed.  ``case.holdout()`` is the
same robot recorded again with another seed, possibly another excitation and clock offset, for the
calibrator's held-out check.  ``CASES`` maps names to cases; ``get_case(name)`` looks one up.
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass, field

from .effects import Effect, effect_from_dict
from .excitation import Excitation, Segment
from .model import DEFAULT_BASE_QUAT, DEFAULT_FIXED_BASE_POS


@dataclass(frozen=True)
class Noise:
    """Standard deviations of zero-mean Gaussian sensor noise added to the log.

    ``position`` rad, ``velocity`` rad/s, ``effort`` N·m (joint states); ``gyro`` rad/s, ``accel``
    m/s², ``orientation`` rad (rotation-vector perturbation of the IMU quaternion); ``base_position``
    m and ``base_orientation`` rad (motion capture).
    """

    position: float = 1e-3
    velocity: float = 0.03
    effort: float = 0.15
    gyro: float = 5e-3
    accel: float = 0.05
    orientation: float = 2e-3
    base_position: float = 1e-3
    base_orientation: float = 2e-3

    def to_dict(self) -> dict:
        return asdict(self)


NOISE = Noise()
HIGH_NOISE = Noise(position=2e-3, velocity=0.05, effort=0.3, gyro=0.01, accel=0.1, orientation=4e-3)
NO_NOISE = Noise(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class SynthCase:
    """One benchmark case.

    - ``name``; ``setup``: ``fixed_base`` or ``floating_base``;
    - ``effects``: hidden effects in the contract's json form (empty: the nominal model);
    - ``excitation``: the command program of the fit recording; ``holdout_excitation``: that of the
      holdout recording (None: the same program, new random draws from the holdout seed);
    - ``noise``: sensor noise; ``time_offset_s`` s added to every recorded time (a recording's clock
      never starts at 0); ``holdout_time_offset_s`` (None: ``time_offset_s + 1000``);
    - ``seed`` of the fit recording; the holdout uses ``seed + holdout_seed_offset``;
    - ``base_pos`` m / ``base_quat`` wxyz of the stand (fixed_base);
    - ``state_rate_hz`` of /joint_states and /imu, ``base_pose_rate_hz`` of /base_pose (divide 500).
    """

    name: str
    setup: str
    effects: tuple[dict, ...]
    excitation: Excitation
    noise: Noise = NOISE
    time_offset_s: float = 12.5
    seed: int = 0
    description: str = ""
    holdout_excitation: Excitation | None = None
    holdout_time_offset_s: float | None = None
    holdout_seed_offset: int = 1000
    base_pos: tuple[float, float, float] = DEFAULT_FIXED_BASE_POS
    base_quat: tuple[float, float, float, float] = DEFAULT_BASE_QUAT
    state_rate_hz: float = 500.0
    base_pose_rate_hz: float = 100.0
    tags: tuple[str, ...] = field(default_factory=tuple)

    def effect_objects(self) -> list[Effect]:
        """The hidden effects as ``effects.Effect`` objects (validated)."""
        return [effect_from_dict(e) for e in self.effects]

    def holdout(self) -> SynthCase:
        """The holdout recording's case: same robot and effects, other seed/excitation/clock."""
        return dataclasses.replace(
            self,
            name=f"{self.name}/holdout",
            excitation=self.holdout_excitation or self.excitation,
            holdout_excitation=None,
            time_offset_s=(
                self.holdout_time_offset_s
                if self.holdout_time_offset_s is not None
                else self.time_offset_s + 1000.0
            ),
            seed=self.seed + self.holdout_seed_offset,
        )

    def to_dict(self) -> dict:
        d = asdict(self)
        d["effects"] = [e.to_dict() for e in self.effect_objects()]
        return d


def _fx(typ: str, joints: list[str], params: dict) -> dict:
    return {"type": typ, "joints": joints, "params": params}


# ---------------------------------------------------------------------------------------------
# Excitation programs
# ---------------------------------------------------------------------------------------------

#: General stand program: every regime once per 30 s cycle.
STAND = Excitation(
    segments=(
        Segment("hold", 2.0),
        Segment("steps", 6.0, amplitude=0.8),
        Segment("ramp", 8.0, f_min=0.08, f_max=0.15),
        Segment("chirp", 8.0, f_min=0.2, f_max=4.0, max_speed=8.0),
        Segment("multisine", 6.0, f_min=0.2, f_max=3.0, max_speed=6.0),
    ),
    command_rate_hz=500.0,
    kp=30.0,
    kd=0.8,
)
#: Slow ramps and holds: dry friction and offsets at steady state.
STAND_SLOW = Excitation(
    segments=(
        Segment("hold", 2.0),
        Segment("ramp", 10.0, f_min=0.05, f_max=0.12),
        Segment("steps", 8.0, amplitude=0.8, dwell_s=(0.8, 1.6)),
        Segment("multisine", 6.0, f_min=0.1, f_max=1.5, max_speed=3.0),
    ),
    command_rate_hz=200.0,
    kp=30.0,
    kd=0.8,
)
KNEES = ("FR_calf_joint", "FL_calf_joint", "RR_calf_joint", "RL_calf_joint")
#: Fast knee motion for torque-speed limits: big steps and fast sines with velocity feedforward
#: (knees only: such amplitudes on hips and thighs make the hanging legs hit each other).
STAND_FAST = Excitation(
    segments=(
        Segment("hold", 1.0),
        Segment("sine", 6.0, amplitude=1.3, f_min=2.0, f_max=3.0),
        Segment("steps", 5.0, amplitude=1.4, dwell_s=(0.3, 0.6)),
        Segment("chirp", 8.0, amplitude=1.3, f_min=0.5, f_max=4.0, max_speed=14.0),
    ),
    command_rate_hz=500.0,
    kp=40.0,
    kd=1.0,
    joints=KNEES,
)
#: Gains vary per segment and a feedforward torque is sent: separates gain scale from strength.
STAND_GAINS = Excitation(
    segments=STAND.segments,
    command_rate_hz=500.0,
    gain_schedule=((20.0, 0.5), (30.0, 1.0), (40.0, 0.7), (25.0, 0.9), (35.0, 0.6)),
    tau_ff_amplitude=2.0,
)
#: Chirps only (fit) vs steps and multisines only (holdout): a different excitation between the two.
STAND_CHIRP_ONLY = Excitation(
    segments=(Segment("chirp", 10.0, f_min=0.2, f_max=5.0, max_speed=8.0),),
    command_rate_hz=500.0,
    kp=30.0,
    kd=0.8,
)
STAND_STEPS_MULTISINE = Excitation(
    segments=(
        Segment("steps", 6.0, amplitude=0.8),
        Segment("multisine", 6.0, f_min=0.3, f_max=4.0, max_speed=7.0),
    ),
    command_rate_hz=250.0,
    kp=25.0,
    kd=0.7,
)
#: Floor program: stand, squat, weight shifts, in-place stepping.
FLOOR = Excitation(
    segments=(
        Segment("hold", 2.0),
        Segment("squat", 4.0),
        Segment("sway", 6.0),
        Segment("step", 6.0),
        Segment("hold", 1.0),
        Segment("sway", 5.0),
        Segment("squat", 3.0),
        Segment("step", 3.0),
    ),
    command_rate_hz=200.0,
    kp=40.0,
    kd=1.0,
)
#: Floor program with feet pushed apart and together, where the foot friction decides sliding.
FLOOR_SPLAY = Excitation(
    segments=(
        Segment("hold", 2.0),
        Segment("splay", 8.0),
        Segment("sway", 5.0),
        Segment("splay", 8.0),
        Segment("step", 4.0),
        Segment("squat", 3.0),
    ),
    command_rate_hz=200.0,
    kp=40.0,
    kd=1.0,
)

# ---------------------------------------------------------------------------------------------
# The benchmark
# ---------------------------------------------------------------------------------------------

_CASES: list[SynthCase] = [
    SynthCase(
        "null",
        "fixed_base",
        (),
        STAND,
        description="nominal model on the stand, standard noise: the calibrator must accept nothing",
        seed=1,
    ),
    SynthCase(
        "null_noiseless",
        "fixed_base",
        (),
        STAND,
        noise=NO_NOISE,
        description="nominal model on the stand without sensor noise: a simulator that reproduces "
        "this generator's driver exactly has zero gap here",
        seed=21,
    ),
    SynthCase(
        "null_floor",
        "floating_base",
        (),
        FLOOR,
        description="nominal model on the floor, standard noise: the calibrator must accept nothing",
        seed=2,
    ),
    SynthCase(
        "coulomb_friction",
        "fixed_base",
        (_fx("coulomb_friction", ["FR_calf_joint"], {"FR_calf_joint": 0.9}),),
        STAND_SLOW,
        seed=3,
    ),
    SynthCase(
        "viscous_damping",
        "fixed_base",
        (_fx("viscous_damping", ["FL_calf_joint"], {"FL_calf_joint": 0.6}),),
        STAND,
        seed=4,
    ),
    SynthCase(
        "armature",
        "fixed_base",
        (_fx("armature", ["RR_calf_joint"], {"RR_calf_joint": 0.03}),),
        STAND,
        seed=5,
    ),
    SynthCase(
        "backlash",
        "fixed_base",
        (_fx("backlash", ["RL_thigh_joint"], {"RL_thigh_joint": 0.03}),),
        STAND,
        seed=6,
    ),
    SynthCase(
        "encoder_offset",
        "floating_base",
        (_fx("encoder_offset", ["FL_calf_joint"], {"FL_calf_joint": 0.04}),),
        FLOOR,
        description="a knee encoder reads 0.04 rad high: the PD holds that leg's true knee 0.04 rad "
        "lower, so the standing trunk tilts (IMU, base pose) and the load shifts between legs",
        seed=7,
    ),
    SynthCase(
        "motor_strength",
        "fixed_base",
        (_fx("motor_strength", ["FL_thigh_joint"], {"FL_thigh_joint": 0.8}),),
        STAND,
        seed=8,
    ),
    SynthCase(
        "torque_speed_limit",
        "fixed_base",
        (
            _fx(
                "torque_speed_limit",
                list(KNEES),
                {j: {"stall_torque": 23.7, "no_load_speed": 15.0} for j in KNEES},
            ),
        ),
        STAND_FAST,
        seed=9,
    ),
    SynthCase(
        "actuator_latency",
        "fixed_base",
        (_fx("actuator_latency", [], {"latency": 0.01}),),
        STAND,
        seed=10,
    ),
    SynthCase(
        "pd_gain_scale",
        "fixed_base",
        (_fx("pd_gain_scale", [], {"kp": 0.8, "kd": 1.2}),),
        STAND_GAINS,
        seed=11,
    ),
    SynthCase(
        "payload",
        "floating_base",
        (_fx("payload", [], {"mass": 1.5, "com": [0.05, 0.0, 0.02]}),),
        FLOOR,
        seed=12,
    ),
    SynthCase(
        "foot_friction",
        "floating_base",
        (_fx("foot_friction", [], {"mu": 0.35}),),
        FLOOR_SPLAY,
        seed=13,
    ),
    # -- concealed variants ------------------------------------------------------------------
    SynthCase(
        "concealed_small_friction",
        "fixed_base",
        (_fx("coulomb_friction", ["RR_hip_joint"], {"RR_hip_joint": 0.35}),),
        STAND_SLOW,
        noise=HIGH_NOISE,
        description="a small friction increase (0.2 -> 0.35 N·m) on one abduction joint under high noise",
        seed=14,
        tags=("concealed",),
    ),
    SynthCase(
        "concealed_latency_one_joint",
        "fixed_base",
        (_fx("actuator_latency", ["RL_calf_joint"], {"latency": 0.006}),),
        STAND,
        description="6 ms latency on one knee only",
        seed=15,
        tags=("concealed",),
    ),
    SynthCase(
        "concealed_holdout_excitation",
        "fixed_base",
        (_fx("armature", ["FL_thigh_joint"], {"FL_thigh_joint": 0.025}),),
        STAND_CHIRP_ONLY,
        holdout_excitation=STAND_STEPS_MULTISINE,
        description="fit on chirps only, held out on steps and multisines at other gains and rate",
        seed=16,
        tags=("concealed",),
    ),
    SynthCase(
        "concealed_time_offset",
        "fixed_base",
        (_fx("viscous_damping", ["RR_thigh_joint"], {"RR_thigh_joint": 3.5}),),
        Excitation(segments=STAND.segments, command_rate_hz=50.0, kp=30.0, kd=0.8),
        time_offset_s=1_700_000_000.25,
        holdout_time_offset_s=1_700_003_600.75,
        description="Unix-epoch clock, 50 Hz commands, damping raised 2 -> 3.5 on one thigh",
        seed=17,
        tags=("concealed",),
    ),
    SynthCase(
        "concealed_small_backlash",
        "fixed_base",
        (_fx("backlash", ["FR_calf_joint"], {"FR_calf_joint": 0.02}),),
        STAND,
        noise=HIGH_NOISE,
        description="0.02 rad backlash on one knee under high noise",
        seed=18,
        tags=("concealed",),
    ),
    SynthCase(
        "concealed_encoder_offset_stand",
        "fixed_base",
        (_fx("encoder_offset", ["FR_thigh_joint"], {"FR_thigh_joint": 0.05}),),
        STAND_SLOW,
        description="a thigh encoder offset on the stand: visible only through the gravity torque "
        "of the hanging leg at its true (shifted) angle",
        seed=20,
        tags=("concealed",),
    ),
    SynthCase(
        "compound_offset_strength",
        "floating_base",
        (
            _fx("encoder_offset", ["RR_hip_joint"], {"RR_hip_joint": -0.05}),
            _fx("motor_strength", ["FR_calf_joint"], {"FR_calf_joint": 0.85}),
        ),
        FLOOR,
        description="two effects at once on the floor: an abduction encoder offset and a weak knee motor",
        seed=19,
        tags=("compound",),
    ),
]

# -- open world: physics outside the calibrator's table ----------------------------------------
#: Chirp and multisine from the start: speed-dependent physics shows in a short recording.
STAND_SPEEDS = Excitation(
    segments=(
        Segment("hold", 1.0),
        Segment("chirp", 5.0, f_min=0.3, f_max=4.0, max_speed=8.0),
        Segment("multisine", 4.0, f_min=0.2, f_max=3.0, max_speed=6.0),
    ),
    command_rate_hz=500.0,
    kp=30.0,
    kd=0.8,
)
_CASES += [
    SynthCase(
        "open_quadratic_drag",
        "fixed_base",
        (_fx("velocity_squared_drag", ["FR_calf_joint"], {"FR_calf_joint": {"drag": 0.06}}),),
        STAND_SPEEDS,
        description="a knee with drag growing with the square of its speed (0.06 N·m·s²/rad², 3.8 N·m at "
        "8 rad/s), a law no effect type of the table has",
        seed=30,
        tags=("open_world",),
    ),
    SynthCase(
        "open_cable_spring",
        "fixed_base",
        (_fx("cable_spring", ["RL_thigh_joint"], {"RL_thigh_joint": {"stiffness": 4.0, "rest_angle": 0.4}}),),
        STAND,
        description="a cable across a thigh joint pulling it towards 0.4 rad with 4 N·m/rad",
        seed=31,
        tags=("open_world",),
    ),
    SynthCase(
        "open_cogging",
        "fixed_base",
        (_fx("cogging_torque", ["FL_calf_joint"], {"FL_calf_joint": {"amplitude": 0.8, "period": 0.3}}),),
        STAND_SLOW,
        description="cogging of a knee motor: 0.8 N·m, periodic in the joint angle with a 0.3 rad period",
        seed=32,
        tags=("open_world",),
    ),
    SynthCase(
        "open_load_friction",
        "fixed_base",
        (_fx("load_friction", ["FL_thigh_joint"], {"FL_thigh_joint": {"coefficient": 0.15}}),),
        STAND_SPEEDS,
        description="gear friction of a thigh growing with its load: 15 % of the motor torque, against the motion",
        seed=35,
        tags=("open_world",),
    ),
]

# -- several effects at once on the stand ------------------------------------------------------
_CASES += [
    SynthCase(
        "compound_friction_drag",
        "fixed_base",
        (
            _fx("coulomb_friction", ["RL_calf_joint"], {"RL_calf_joint": 1.0}),
            _fx("velocity_squared_drag", ["FR_calf_joint"], {"FR_calf_joint": {"drag": 0.06}}),
        ),
        STAND_SPEEDS,
        description="a table effect and one outside it on two knees: dry friction 1.0 N·m and a "
        "quadratic drag of 0.06 N·m·s²/rad²",
        seed=33,
        tags=("compound", "open_world"),
    ),
    SynthCase(
        "compound_knees_strength_damping",
        "fixed_base",
        (
            _fx("motor_strength", list(KNEES), {j: 0.8 for j in KNEES}),
            _fx("viscous_damping", ["FR_hip_joint"], {"FR_hip_joint": 2.5}),
        ),
        STAND,
        description="every knee motor of one weak batch (strength 0.8) and one abduction joint with "
        "more damping (1 -> 2.5 N·m·s/rad)",
        seed=34,
        tags=("compound",),
    ),
]

CASES: dict[str, SynthCase] = {c.name: c for c in _CASES}


def get_case(name: str) -> SynthCase:
    """The benchmark case called ``name``."""
    try:
        return CASES[name]
    except KeyError as e:
        raise KeyError(f"unknown synthetic case {name!r}; known: {', '.join(CASES)}") from e
