"""Robot configurations, one module per robot, registered into ``legged_lab.robots``.

``ROBOTS`` maps a robot name to a factory that returns a fresh ``RobotCfg`` on every call, so a
caller may edit its copy (gains, calibration path) without touching anyone else's. Importing this
package registers them (pyproject names it in the ``legged_lab.robots`` entry-point group), so
``legged_lab.robots.get_robot(name)`` finds them. The model files themselves stay in the installed
packages named by each config; nothing is copied here.
"""

from __future__ import annotations

from collections.abc import Callable

from assets import g1, go1, mini_cheetah, spot
from legged_lab.robots import RobotCfg, register_robot

ROBOTS: dict[str, Callable[[], RobotCfg]] = {
    "go1": go1.make,
    "mini_cheetah": mini_cheetah.make,
    "spot": spot.make,
    "g1": g1.make,
}

for _name, _factory in ROBOTS.items():
    register_robot(_name, _factory)
