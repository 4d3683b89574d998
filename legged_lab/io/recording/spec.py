"""Constants of recording format version 1 (``docs/formats/recording.md``): metadata values,
topics and their message types, and the fields of each topic in the order the reader returns them.
"""

from __future__ import annotations

FORMAT_VERSION = "1"
METADATA_NAME = "legged_lab.recording"
SETUPS = ("fixed_base", "floating_base")
CONTROLS = ("joint_pd",)

#: ROS 2 message type of each topic (the JSON messages mirror these structures).
TOPIC_TYPES = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/joint_commands": "legged_lab_msgs/msg/JointCommand",
    "/imu": "sensor_msgs/msg/Imu",
    "/base_pose": "geometry_msgs/msg/PoseStamped",
}
_REQUIRED_TOPICS = ("/joint_states", "/joint_commands")
#: Per-joint array fields of the joint topics, in message order.
_JOINT_FIELDS = {
    "/joint_states": ("position", "velocity", "effort"),
    "/joint_commands": ("position", "velocity", "effort", "kp", "kd"),
}
#: Value paths of the vector topics, in the column order of the arrays we return
#: (quaternions w first). ROS 2 PoseStamped nests the pose one level deeper than the JSON form.
_IMU_PATHS = tuple(
    [("orientation", c) for c in "wxyz"]
    + [("angular_velocity", c) for c in "xyz"]
    + [("linear_acceleration", c) for c in "xyz"]
)
_VECTOR_PATHS = {
    ("/imu", "json"): _IMU_PATHS,
    ("/imu", "ros2"): _IMU_PATHS,
    ("/base_pose", "json"): tuple([("position", c) for c in "xyz"] + [("orientation", c) for c in "wxyz"]),
    ("/base_pose", "ros2"): tuple(
        [("pose", "position", c) for c in "xyz"] + [("pose", "orientation", c) for c in "wxyz"]
    ),
}

_NS_PER_S = 1_000_000_000
