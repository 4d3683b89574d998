"""Small valid recordings for the recording fault tests, and an exact comparison of two reads."""

from __future__ import annotations

import numpy as np

from legged_lab.io.recording import BasePoses, ImuSamples, JointCommands, JointStates, Recording

NAMES = ["FL_hip", "FL_thigh", "FL_calf", "FR_hip", "FR_thigh", "FR_calf"]
TOPIC_FIELDS = {
    "joint_states": ("time", "position", "velocity", "effort"),
    "joint_commands": ("time", "position", "velocity", "effort", "kp", "kd"),
    "imu": ("time", "orientation", "angular_velocity", "linear_acceleration"),
    "base_pose": ("time", "position", "orientation"),
}


def make_recording(T: int = 30, seed: int = 0) -> Recording:
    """Every topic, seeded random float64 values, 500 Hz from t = 3.5 s."""
    rng = np.random.default_rng(seed)
    J = len(NAMES)
    t = 3.5 + 0.002 * np.arange(T)
    quat = rng.standard_normal((T, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    r = rng.standard_normal
    return Recording(
        robot="go1", setup="floating_base", control="joint_pd", joint_names=list(NAMES),
        joint_states=JointStates(t, r((T, J)), r((T, J)), r((T, J))),
        joint_commands=JointCommands(t + 0.001, r((T, J)), r((T, J)), r((T, J)), r((T, J)), r((T, J))),
        imu=ImuSamples(t + 0.0003, quat, r((T, 3)), r((T, 3))),
        base_pose=BasePoses(t[::2] + 0.0001, r(((T + 1) // 2, 3)), quat[::2]),
        description="fault test",
    )


def prefix_of(part: Recording, whole: Recording) -> bool:
    """True if every topic of ``part`` holds the first samples of ``whole``'s, bit for bit."""
    for topic, fields in TOPIC_FIELDS.items():
        a, b = getattr(part, topic), getattr(whole, topic)
        if a is None:
            continue
        if b is None:
            return False
        n = len(a.time)
        for f in fields:
            x, y = getattr(a, f), getattr(b, f)[:n]
            if x.shape != y.shape or not np.array_equal(x, y):
                return False
    return part.joint_names == whole.joint_names and part.robot == whole.robot


def same_values(a: Recording, b: Recording) -> bool:
    """True if ``a`` and ``b`` hold the same samples, bit for bit, and the same metadata."""
    for topic in TOPIC_FIELDS:
        x, y = getattr(a, topic), getattr(b, topic)
        if (x is None) != (y is None) or (x is not None and len(x.time) != len(y.time)):
            return False
    return (prefix_of(a, b) and a.setup == b.setup and a.control == b.control
            and a.description == b.description)
