"""Joint-level actuator models shared by training, calibration, sim2sim and the trajectory
optimizer's rollout check.

The names load on first use (PEP 562), so that ``from legged_lab.actuators import pd_torque``
imports neither torch nor the torch-only models: the plain-MuJoCo loops that run the numpy path of
the laws (``tools/trajopt/simulate.py``) start without torch.
"""

from __future__ import annotations

import importlib

_HOME = {
    "backlash_pd": "backlash", "clip_torque": "dc_motor", "torque_speed_limit": "dc_motor", "DelayBuffer": "delay",
    "ActuatorCfg": "joint_actuator", "JointActuator": "joint_actuator", "pd_torque": "pd",
}

__all__ = ["ActuatorCfg", "DelayBuffer", "JointActuator", "backlash_pd", "clip_torque", "pd_torque",
           "torque_speed_limit"]


def __getattr__(name: str):
    if name not in _HOME:
        raise AttributeError(f"module 'legged_lab.actuators' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"legged_lab.actuators.{_HOME[name]}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
