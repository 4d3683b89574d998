"""Robot configurations, one module per robot.

``ROBOTS`` maps a robot name to a factory that returns a fresh ``RobotCfg`` on every call, so a
caller may edit its copy (gains, calibration path) without touching anyone else's. The model files
themselves stay in the installed packages named by each config; nothing is copied here.
"""

from __future__ import annotations

from collections.abc import Callable

from assets import g1, go1, mini_cheetah, spot
from legged_lab.robots import RobotCfg

ROBOTS: dict[str, Callable[[], RobotCfg]] = {
    "go1": go1.make,
    "mini_cheetah": mini_cheetah.make,
    "spot": spot.make,
    "g1": g1.make,
}


def get(name: str) -> RobotCfg:
    """A fresh config of the robot called ``name``; ``KeyError`` listing the valid names otherwise."""
    try:
        factory = ROBOTS[name]
    except KeyError:
        raise KeyError(f"unknown robot {name!r}; valid robots: {sorted(ROBOTS)}") from None
    return factory()
