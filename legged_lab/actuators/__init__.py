"""Joint-level actuator models shared by training and calibration."""

from legged_lab.actuators.backlash import backlash_pd
from legged_lab.actuators.dc_motor import clip_torque, torque_speed_limit
from legged_lab.actuators.delay import DelayBuffer
from legged_lab.actuators.joint_actuator import ActuatorCfg, JointActuator
from legged_lab.actuators.pd import pd_torque

__all__ = ["ActuatorCfg", "DelayBuffer", "JointActuator", "backlash_pd", "clip_torque", "pd_torque",
           "torque_speed_limit"]
