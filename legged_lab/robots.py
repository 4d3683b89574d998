"""Robot configuration: which model file, joint order, default pose, gains, limits and feet.

A robot config is data. The model itself is loaded from an installed package (never copied into
this repository), then edited through MjSpec by the scene builder. This module holds the dataclass,
the helpers that turn its pattern dicts into per-joint lists in joint order, and the robot
registry: a package registers factories with ``register_robot(name, factory)`` from a module that
it names in an entry point of the group ``legged_lab.robots`` (this repository's robots are in
``assets/``); ``get_robot`` and ``robot_names`` load those modules on first use.
"""

from __future__ import annotations

import importlib.resources
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import mujoco


@dataclass
class RobotCfg:
    """One robot. Per-joint values are dicts of regular expression -> value, matched in order
    against ``joint_names`` (first match wins), like legged_gym's and mjlab's configs."""

    name: str = ""
    model_package: str = ""
    """Installed Python package that ships the MJCF file."""
    model_file: str = ""
    """Path of the MJCF file inside ``model_package``."""
    license_file: str = ""
    """Path of the model's license inside ``model_package`` (kept with the model, shown by ``legged_lab.list``)."""
    joint_names: list[str] = field(default_factory=list)
    """Actuated joints in policy/action order."""
    base_body: str = ""
    imu_site: str | None = None
    foot_bodies: list[str] = field(default_factory=list)
    allowed_contact_bodies: list[str] = field(default_factory=list)
    """Bodies that may touch the ground; any other body touching it ends the episode."""
    init_base_height: float = 0.3
    """Base height of the default standing pose above flat ground, m."""
    default_joint_pos: dict[str, float] = field(default_factory=dict)
    """Default standing pose, rad."""
    kp: dict[str, float] = field(default_factory=dict)
    """PD stiffness, N·m/rad."""
    kd: dict[str, float] = field(default_factory=dict)
    """PD damping, N·m·s/rad."""
    torque_limit: dict[str, float] = field(default_factory=dict)
    """Motor torque limit, N·m."""
    velocity_limit: dict[str, float] = field(default_factory=dict)
    """Joint speed limit, rad/s."""
    action_scale: float = 0.25
    """Joint-position residual scale, rad per unit action."""
    nconmax: int = 32
    """Contacts allocated per world (MuJoCo Warp)."""
    njmax: int = 128
    """Constraint rows allocated per world (MuJoCo Warp)."""
    spec_edit: Callable[[mujoco.MjSpec], None] | None = None
    """Edits applied to the loaded MjSpec before the scene builder adds actuators (corrections)."""
    sources: dict[str, str] = field(default_factory=dict)
    """Where each number comes from."""
    calibration: str | None = None
    """Path of a calibrated.yaml written by tools.calibrate; applied when the scene is built."""

    def model_path(self) -> Path:
        """Absolute path of the MJCF file in its installed package."""
        try:
            root = importlib.resources.files(self.model_package)
        except ModuleNotFoundError as e:
            raise FileNotFoundError(
                f"robot {self.name!r}: package {self.model_package!r} that ships its model is not installed "
                f"(pip install {self.model_package.replace('_', '-')})"
            ) from e
        path = Path(str(root)) / self.model_file
        if not path.is_file():
            raise FileNotFoundError(f"robot {self.name!r}: model file {path} not found in {self.model_package}")
        return path

    def license_path(self) -> Path | None:
        if not self.license_file:
            return None
        return Path(str(importlib.resources.files(self.model_package))) / self.license_file

    def load_spec(self) -> mujoco.MjSpec:
        """The robot's MjSpec with this config's corrections applied."""
        spec = mujoco.MjSpec.from_file(str(self.model_path()))
        if self.spec_edit is not None:
            self.spec_edit(spec)
        return spec

    def per_joint(self, values: dict[str, float], what: str) -> list[float]:
        """Resolve a pattern dict into a list in joint order."""
        return resolve_joint_values(values, self.joint_names, f"robot {self.name!r} field {what!r}")


def resolve_joint_values(values: dict[str, float], joint_names: list[str], where: str = "") -> list[float]:
    """Map ``{regex: value}`` onto ``joint_names``; every joint must match some pattern.

    Returns a list of length ``len(joint_names)``.
    """
    compiled = []
    for pattern, value in values.items():
        try:
            compiled.append((re.compile(pattern), value))
        except (re.error, TypeError) as e:
            raise ValueError(f"{where}: pattern {pattern!r} is not a regular expression ({e})") from None
    out: list[float] = []
    for name in joint_names:
        for pattern, value in compiled:
            if pattern.fullmatch(name):
                out.append(float(value))
                break
        else:
            raise ValueError(f"{where}: no pattern matches joint {name!r}; patterns: {list(values)}")
    return out


ENTRY_POINT_GROUP = "legged_lab.robots"

_ROBOTS: dict[str, Callable[[], RobotCfg]] = {}
_loaded = False


def register_robot(name: str, factory: Callable[[], RobotCfg]) -> None:
    """Make ``get_robot(name)`` return ``factory()``, a fresh config on every call."""
    if name in _ROBOTS and _ROBOTS[name] is not factory:
        raise ValueError(f"robot {name!r} is registered twice")
    _ROBOTS[name] = factory


def _load_entry_points() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    from legged_lab.registry import load_entry_points

    load_entry_points(ENTRY_POINT_GROUP, "robot")


def get_robot(name: str) -> RobotCfg:
    """A fresh config of the robot called ``name``, which the caller may edit; ``KeyError`` listing
    the registered names otherwise."""
    _load_entry_points()
    try:
        factory = _ROBOTS[name]
    except KeyError:
        raise KeyError(f"unknown robot {name!r}; valid robots: {robot_names()}") from None
    return factory()


def robot_names() -> list[str]:
    _load_entry_points()
    return sorted(_ROBOTS)
