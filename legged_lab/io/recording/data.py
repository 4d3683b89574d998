"""The in-memory form of a recording: one dataclass per topic and :class:`Recording`.

Per-joint arrays follow ``Recording.joint_names``; quaternions are **w x y z**.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class JointStates:
    """``/joint_states``: what the robot measured. Columns follow ``Recording.joint_names``.

    Attributes:
        time: (T,) float64, s.
        position: (T, J) rad.
        velocity: (T, J) rad/s.
        effort: (T, J) N·m.
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


@dataclass
class JointCommands:
    """``/joint_commands``: what was sent to the drivers, at the time it was sent.

    Each driver applies ``tau = kp*(position - q) + kd*(velocity - qd) + effort``, clipped to
    the motor limit, and holds the command until the next one.

    Attributes:
        time: (T,) float64, s.
        position: (T, J) rad.
        velocity: (T, J) rad/s.
        effort: (T, J) feedforward torque ``tau_ff``, N·m.
        kp: (T, J) N·m/rad.
        kd: (T, J) N·m·s/rad.
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    kp: np.ndarray
    kd: np.ndarray


@dataclass
class ImuSamples:
    """``/imu``: body-frame IMU.

    Attributes:
        time: (T,) float64, s.
        orientation: (T, 4) quaternion, **w x y z**.
        angular_velocity: (T, 3) rad/s.
        linear_acceleration: (T, 3) m/s².
    """

    time: np.ndarray
    orientation: np.ndarray
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray


@dataclass
class BasePoses:
    """``/base_pose``: world-frame base pose, e.g. from motion capture.

    Attributes:
        time: (T,) float64, s.
        position: (T, 3) m.
        orientation: (T, 4) quaternion, **w x y z**.
    """

    time: np.ndarray
    position: np.ndarray
    orientation: np.ndarray


@dataclass
class Recording:
    """A whole recording in memory.

    Attributes:
        robot: asset name, e.g. ``"go1"``.
        setup: ``"fixed_base"`` or ``"floating_base"``.
        control: ``"joint_pd"``.
        joint_names: (J,) the column order of every per-joint array.
        joint_states, joint_commands: the required topics.
        imu, base_pose: the optional topics, ``None`` when absent.
        base_pos: (3,) m, world position of the welded base (``fixed_base``).
        base_quat: (4,) w x y z, world orientation of the welded base (``fixed_base``).
        description: free text.
        path: the file it was read from, if any.
        skipped_messages: how many bad messages ``read_recording(skip_bad=True)`` dropped.
    """

    robot: str
    setup: str
    control: str
    joint_names: list[str]
    joint_states: JointStates
    joint_commands: JointCommands
    imu: ImuSamples | None = None
    base_pose: BasePoses | None = None
    base_pos: np.ndarray | None = None
    base_quat: np.ndarray | None = None
    description: str = ""
    path: str | None = None
    skipped_messages: int = 0
