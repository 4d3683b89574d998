"""Config dataclasses of the batched environment: terms grouped into managers (mjlab style)."""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from legged_lab.actuators import ActuatorCfg
from legged_lab.robots import RobotCfg, resolve_joint_values
from legged_lab.sim.scene import SceneCfg, TerrainCfg


@dataclass
class ObsTermCfg:
    """One observation term; it enters the group as ``clip(scale * (value + noise))``."""

    func: Callable[..., Any] | None = None
    params: dict[str, Any] = field(default_factory=dict)
    scale: float = 1.0
    clip: float | None = None
    noise: float = 0.0
    """Half width of uniform noise added to the raw value (in the term's units) when the group is noisy."""
    name: str | None = None
    """Spec name (policy.md) when it differs from the dict key."""


@dataclass
class ObsGroupCfg:
    terms: dict[str, ObsTermCfg] = field(default_factory=dict)
    noise: bool = True
    """Add each term's noise (off for the privileged critic group)."""


@dataclass
class RewardTermCfg:
    func: Callable[..., Any] | None = None
    weight: float = 0.0
    """Per second: the step reward is ``weight * value * control_dt``."""
    params: dict[str, Any] = field(default_factory=dict)


@dataclass
class TerminationTermCfg:
    func: Callable[..., Any] | None = None
    params: dict[str, Any] = field(default_factory=dict)
    time_out: bool = False
    """A time-out ends the episode without being a failure (reported as ``time_outs``)."""


@dataclass
class EventTermCfg:
    func: Callable[..., Any] | None = None
    mode: str = "reset"
    """"startup" (once, all worlds), "reset" (worlds being reset) or "interval"."""
    params: dict[str, Any] = field(default_factory=dict)
    interval_s: tuple[float, float] = (10.0, 15.0)
    """For "interval": range the per-world period is drawn from, s."""


@dataclass
class VelocityCommandCfg:
    lin_vel_x: tuple[float, float] = (-1.0, 1.0)
    """m/s"""
    lin_vel_y: tuple[float, float] = (-0.6, 0.6)
    """m/s"""
    ang_vel_z: tuple[float, float] = (-1.0, 1.0)
    """rad/s"""
    resampling_time_s: tuple[float, float] = (4.0, 6.0)
    standing_fraction: float = 0.05
    """Share of resamples that command zero velocity."""


@dataclass
class ActionCfg:
    scale: float | None = None
    """Joint-position residual scale, rad per unit action; None uses the robot's."""
    clip: float = 100.0
    """Actions are clipped to [-clip, clip] before scaling."""


@dataclass
class EnvCfg:
    num_envs: int = 4096
    robot: RobotCfg = field(default_factory=RobotCfg)
    scene: SceneCfg = field(default_factory=SceneCfg)
    terrain: TerrainCfg = field(default_factory=TerrainCfg)
    actuator: ActuatorCfg = field(default_factory=ActuatorCfg)
    decimation: int = 4
    """Physics steps per policy step."""
    episode_length_s: float = 20.0
    actions: ActionCfg = field(default_factory=ActionCfg)
    commands: Any = field(default_factory=VelocityCommandCfg)
    """Settings handed to ``command_class``."""
    command_class: Callable[..., Any] | None = None
    """Factory ``(env, commands_cfg)`` of the env's command; None is ``VelocityCommand``. The
    object keeps ``command`` (num_envs, k) and implements ``resample(mask)`` (called at each reset,
    before the reset events, so that an event can start a world from what was sampled),
    ``step(dt)`` (once per policy step, after resets) and ``ranges()`` (the policy.md entry).
    Tasks keep their per-world state here: a reference clock, a jump command, a style code."""
    observations: dict[str, ObsGroupCfg] = field(default_factory=dict)
    rewards: dict[str, RewardTermCfg] = field(default_factory=dict)
    terminations: dict[str, TerminationTermCfg] = field(default_factory=dict)
    events: dict[str, EventTermCfg] = field(default_factory=dict)
    randomized_fields: tuple[str, ...] = ("geom_friction", "body_mass", "body_ipos")
    """Model fields allocated per world so events can randomize them."""
    contact_threshold: float = 0.0
    """A geom counts as touching the ground below this signed distance, m."""
    capture_graph: bool = True
    """Replay the physics step as a captured Warp graph (CUDA and CPU)."""
    capture_step: bool = True
    """On CUDA, also capture the rest of the step (actions, actuator law, terms, masked resets) as
    CUDA graphs, after a few eager steps; a capture that fails leaves the step eager, with a
    warning. Needs ``capture_graph``; no effect on CPU. It removes the host's launch of each eager op
    between the physics steps, which at thousands of worlds costs more than the ops themselves."""
    capture_mode: str = "whole"
    """How ``capture_step`` records the step: "whole" (one CUDA graph: the torch work and MuJoCo
    Warp's physics, its solver loop a conditional node, one launch per step; falls back to "split"
    if the capture fails) or "split" (three torch graphs replayed around Warp's physics graph,
    ``2 + 2 * decimation`` launches per step)."""
    compile_step: bool = True
    """On CUDA, fuse the step's pure-torch parts (actuator law, terms) with ``torch.compile``
    (Inductor + Triton), compiled during the first eager steps, before capture; a part that does not
    compile whole runs eagerly, with a warning. No effect on CPU."""


_CHOICES = {"capture_mode": ("whole", "split"), "actuator.type": ("ideal_pd", "dc_motor"), "terrain.type": ("plane",)}


def _range_error(key: str, value, lowest: float | None = None, integer: bool = False, unit: str = "") -> str | None:
    """A ``(low, high)`` setting that is not two numbers with ``lowest <= low <= high``."""
    kind = "integers" if integer else "numbers"
    bound = "" if lowest is None else f" >= {lowest:g}"
    ok = (isinstance(value, (tuple, list)) and len(value) == 2
          and all(isinstance(v, int) if integer else isinstance(v, (int, float)) and math.isfinite(v) for v in value)
          and value[0] <= value[1] and (lowest is None or value[0] >= lowest))
    if ok:
        return None
    shown = list(value) if isinstance(value, (tuple, list)) else value
    return f"{key}: expected [low, high], two {kind}{bound} with low <= high{f' ({unit})' if unit else ''}, got {shown!r}"


# (field, what its values must be, unit) of the robot's per-joint pattern dicts
_PER_JOINT = (("kp", "nonnegative", "N m/rad"), ("kd", "nonnegative", "N m s/rad"), ("torque_limit", "positive", "N m"),
              ("velocity_limit", "positive", "rad/s"), ("default_joint_pos", "finite", "rad"))
_VALUE_RULES = {"nonnegative": ("a number >= 0", lambda v: v >= 0), "positive": ("a positive number", lambda v: v > 0),
                "finite": ("a finite number", lambda v: True)}


def _per_joint_error(robot: RobotCfg) -> str | None:
    for field_name, rule, unit in _PER_JOINT:
        patterns = getattr(robot, field_name)
        try:  # every joint must match a pattern; the env resolves them the same way
            resolve_joint_values(patterns, robot.joint_names, f"env.robot.{field_name}")
        except (ValueError, TypeError) as e:
            return str(e)
        expected, holds = _VALUE_RULES[rule]
        for pattern, value in patterns.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and holds(value)):
                return f"env.robot.{field_name}[{pattern!r}]: expected {expected} ({unit}), got {value!r}"
    return None


def _velocity_command_error(c: VelocityCommandCfg) -> str | None:
    for name, unit in (("lin_vel_x", "m/s"), ("lin_vel_y", "m/s"), ("ang_vel_z", "rad/s"), ("resampling_time_s", "s")):
        if error := _range_error(f"env.commands.{name}", getattr(c, name), unit=unit):
            return error
    if not c.resampling_time_s[0] > 0:
        return f"env.commands.resampling_time_s: expected a positive low end (s), got {list(c.resampling_time_s)}"
    if not 0 <= c.standing_fraction <= 1:
        return f"env.commands.standing_fraction: expected a share in [0, 1], got {c.standing_fraction!r}"
    return None


_POSITIVE_PARAMS = ("std", "sigma", "period_s")
"""Term parameters that are widths or periods: a squared exponential of width 0 divides by zero."""


def _positive_params_error(where: str, params: dict | None) -> str | None:
    for key, value in (params or {}).items():
        if key in _POSITIVE_PARAMS and isinstance(value, (int, float)) and not (math.isfinite(value) and value > 0):
            return f"{where}.{key}: expected a positive number, got {value!r}"
    return None


def _term_signature_error(where: str, func: Callable[..., Any] | None, params: dict | None, passed: tuple[str, ...]) -> str | None:
    """A term's ``params`` against its function: the managers call ``func(*passed, **params)``
    (``passed`` = ("env",) or ("env", "mask") for events), so a misspelt or missing parameter would
    otherwise surface as a TypeError from inside the first step."""
    if func is None:
        return f"{where}.func: expected a function, got None"
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):  # a builtin or C callable: nothing to check against
        return None
    accepted = [n for n, q in sig.parameters.items() if q.kind in (q.POSITIONAL_OR_KEYWORD, q.KEYWORD_ONLY)]
    takes_any = any(q.kind is q.VAR_KEYWORD for q in sig.parameters.values())
    named = f"{getattr(func, '__module__', '')}.{getattr(func, '__name__', repr(func))}".lstrip(".")
    unknown = [k for k in (params or {}) if k not in accepted[len(passed):] and not takes_any]
    if unknown:
        return (f"{where}.params: {unknown[0]!r} is not a parameter of {named}; "
                f"it takes {accepted[len(passed):] or 'none'} after {', '.join(passed)}")
    missing = [n for n in accepted[len(passed):] if sig.parameters[n].default is inspect.Parameter.empty
               and n not in (params or {})]
    if missing:
        return f"{where}.params: {named} needs {missing[0]!r}, which is not set"
    return None


def _terms_signature_error(cfg: EnvCfg) -> str | None:
    groups = [(f"env.rewards.{n}", t, ("env",)) for n, t in cfg.rewards.items()]
    groups += [(f"env.terminations.{n}", t, ("env",)) for n, t in cfg.terminations.items()]
    groups += [(f"env.events.{n}", t, ("env", "mask")) for n, t in cfg.events.items()]
    groups += [(f"env.observations.{g}.terms.{n}", t, ("env",)) for g, grp in cfg.observations.items()
               for n, t in grp.terms.items()]
    for where, term, passed in groups:
        if error := _term_signature_error(where, term.func, term.params, passed):
            return error
    return None


_NONNEGATIVE_EVENT_PARAMS = ("friction", "strength")
"""Words of the event parameters whose ``[low, high]`` must stay >= 0."""


def _event_error(events: dict[str, EventTermCfg]) -> str | None:
    """Modes, intervals, and the ``*_range``/``*_scale`` parameters of the randomization terms: a pair
    is ``[low, high]`` with low <= high, a single ``*_range`` number a half-width >= 0."""
    for name, term in events.items():
        if term.mode not in ("startup", "reset", "interval"):
            return f"env.events.{name}.mode: expected 'startup', 'reset' or 'interval', got {term.mode!r}"
        if term.mode == "interval":
            if error := _range_error(f"env.events.{name}.interval_s", term.interval_s, unit="s"):
                return error
            if not term.interval_s[0] > 0:
                return f"env.events.{name}.interval_s: expected a positive low end (s), got {list(term.interval_s)}"
        for key, value in (term.params or {}).items():
            if not key.endswith(("_range", "_scale", "_strength")):
                continue
            where = f"env.events.{name}.params.{key}"
            if isinstance(value, (tuple, list)):
                # A negative friction coefficient or motor strength is no physical value.
                lowest = 0 if any(word in key for word in _NONNEGATIVE_EVENT_PARAMS) else None
                if error := _range_error(where, value, lowest):
                    return error
            elif key.endswith("_range") and isinstance(value, (int, float)) and not value >= 0:
                return f"{where}: expected a half-width >= 0 or [low, high], got {value!r}"
    return None


def config_error(cfg: EnvCfg) -> str | None:
    """The first setting of ``cfg`` outside its allowed values, as a message naming the field and
    what was expected; None when all are valid. Both the env and the CLI's config check call it, the
    CLI before anything is built."""
    values = {"capture_mode": cfg.capture_mode, "actuator.type": cfg.actuator.type, "terrain.type": cfg.terrain.type}
    for name, allowed in _CHOICES.items():
        if values[name] not in allowed:
            expected = " or ".join(repr(a) for a in allowed)
            return f"env.{name}: expected {expected}, got {values[name]!r}"
    act, robot = cfg.actuator, cfg.robot
    for key in ("solver_iterations", "solver_ls_iterations"):
        value = getattr(cfg.scene, key)
        if value is not None and not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
            return f"env.scene.{key}: expected null (the model's own) or an integer >= 1, got {value!r}"
    positive = {"env.decimation": cfg.decimation, "env.episode_length_s": cfg.episode_length_s,
                "env.scene.timestep": cfg.scene.timestep,
                "env.actions.clip": cfg.actions.clip, "env.actuator.no_load_speed_scale": act.no_load_speed_scale,
                "env.robot.action_scale": robot.action_scale, "env.robot.init_base_height": robot.init_base_height}
    if cfg.actions.scale is not None:
        positive["env.actions.scale"] = cfg.actions.scale
    for key, value in positive.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            return f"{key}: expected a positive number, got {value!r}"
    if not (isinstance(act.max_delay_steps, int) and act.max_delay_steps >= 0):
        return f"env.actuator.max_delay_steps: expected an integer >= 0 (physics steps), got {act.max_delay_steps!r}"
    if error := _range_error("env.actuator.delay_steps", act.delay_steps, 0, integer=True, unit="physics steps"):
        return error
    if act.delay_steps[1] > act.max_delay_steps:
        return (f"env.actuator.delay_steps: the upper end {act.delay_steps[1]} exceeds env.actuator.max_delay_steps="
                f"{act.max_delay_steps}, the delay buffer's capacity; raise max_delay_steps too")
    if error := _range_error("env.actuator.motor_strength", act.motor_strength, 0):
        return error
    if not robot.joint_names:
        return (f"env.robot.joint_names: expected at least one actuated joint of robot {robot.name!r}, got "
                f"{list(robot.joint_names)!r}")
    if error := _per_joint_error(robot):
        return error
    if not (cfg.terrain.friction >= 0 and cfg.terrain.size >= 0):
        return f"env.terrain: friction and size (m) must be >= 0, got {cfg.terrain.friction!r} and {cfg.terrain.size!r}"
    if isinstance(cfg.commands, VelocityCommandCfg) and (error := _velocity_command_error(cfg.commands)):
        return error
    if error := _event_error(cfg.events):
        return error
    for term_name, term in cfg.rewards.items():
        if not math.isfinite(term.weight):
            return f"env.rewards.{term_name}.weight: expected a finite number, got {term.weight!r}"
        if error := _positive_params_error(f"env.rewards.{term_name}.params", term.params):
            return error
    if error := _terms_signature_error(cfg):
        return error
    for group_name, group in cfg.observations.items():
        for term_name, term in group.terms.items():
            if term.clip is not None and not (math.isfinite(term.clip) and term.clip > 0):
                # clip(x, -c, c) with c < 0 is the constant -c whatever x is.
                return (f"env.observations.{group_name}.terms.{term_name}.clip: expected a positive number "
                        f"or null (no clip), got {term.clip!r}")
            if not (math.isfinite(term.noise) and term.noise >= 0):
                return f"env.observations.{group_name}.terms.{term_name}.noise: expected a number >= 0, got {term.noise!r}"
            if error := _positive_params_error(f"env.observations.{group_name}.terms.{term_name}.params", term.params):
                return error
    return None
