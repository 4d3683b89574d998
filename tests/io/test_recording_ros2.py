"""legged_lab.io.recording, ROS 2 encoding: the fast CDR codec against the mcap_ros2 reference
implementation, and the ros2msg layouts that select it."""

from __future__ import annotations

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer
from recording_files import (
    NAMES,
    J,
    expect_error,
    make_recording,
    ros2_joint_topics,
    ros2_time,
    write_raw_ros2,
)

from legged_lab.io.recording import ROS2_SCHEMAS, read_recording, write_recording


def test_our_cdr_decodes_with_mcap_ros2(tmp_path):
    rec = make_recording(T=6)
    path = tmp_path / "ros2.mcap"
    write_recording(path, rec, encoding="ros2")
    seen = {}
    with open(path, "rb") as f:
        for _, ch, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            seen.setdefault(ch.topic, []).append(msg)
    js = seen["/joint_states"][2]
    assert list(js.name) == NAMES
    np.testing.assert_array_equal(js.position, rec.joint_states.position[2])
    np.testing.assert_array_equal(seen["/joint_commands"][4].kd, rec.joint_commands.kd[4])
    imu = seen["/imu"][1]
    q = rec.imu.orientation[1]
    assert [imu.orientation.w, imu.orientation.x, imu.orientation.y, imu.orientation.z] == list(q)
    assert imu.linear_acceleration.z == rec.imu.linear_acceleration[1, 2]
    pose = seen["/base_pose"][0]
    assert pose.pose.position.y == rec.base_pose.position[0, 1]
    assert pose.pose.orientation.w == rec.base_pose.orientation[0, 0]
    t_ns = round(rec.joint_states.time[2] * 1e9)
    assert (js.header.stamp.sec, js.header.stamp.nanosec) == divmod(t_ns, 10**9)


def test_our_cdr_bytes_equal_mcap_ros2_encoder(tmp_path):
    rec = make_recording(T=3)
    ours = tmp_path / "ours.mcap"
    write_recording(ours, rec, encoding="ros2")

    def raw(path):
        out = {}
        with open(path, "rb") as f:
            for _, ch, msg in make_reader(f).iter_messages(log_time_order=False):
                out.setdefault(ch.topic, []).append((msg.log_time, msg.data))
        return out

    mine = raw(ours)
    with open(path := tmp_path / "ref.mcap", "wb") as f:
        w = Ros2Writer(f)
        for topic, type_name in (
            ("/joint_states", "sensor_msgs/msg/JointState"),
            ("/joint_commands", "legged_lab_msgs/msg/JointCommand"),
            ("/imu", "sensor_msgs/msg/Imu"),
            ("/base_pose", "geometry_msgs/msg/PoseStamped"),
        ):
            schema = w.register_msgdef(type_name, ROS2_SCHEMAS[type_name])
            for i, (lt, _) in enumerate(mine[topic]):
                h = {"stamp": {"sec": lt // 10**9, "nanosec": lt % 10**9}}
                if topic == "/joint_states":
                    s = rec.joint_states
                    m = {
                        "name": NAMES,
                        "position": s.position[i],
                        "velocity": s.velocity[i],
                        "effort": s.effort[i],
                    }
                    h["frame_id"] = ""
                elif topic == "/joint_commands":
                    c = rec.joint_commands
                    m = {
                        "name": NAMES,
                        "position": c.position[i],
                        "velocity": c.velocity[i],
                        "effort": c.effort[i],
                        "kp": c.kp[i],
                        "kd": c.kd[i],
                    }
                    h["frame_id"] = ""
                elif topic == "/imu":
                    q = rec.imu.orientation[i]
                    m = {
                        "orientation": dict(zip("wxyz", q)),
                        "angular_velocity": dict(zip("xyz", rec.imu.angular_velocity[i])),
                        "linear_acceleration": dict(zip("xyz", rec.imu.linear_acceleration[i])),
                    }
                    h["frame_id"] = "imu"
                else:
                    q = rec.base_pose.orientation[i]
                    m = {
                        "pose": {
                            "position": dict(zip("xyz", rec.base_pose.position[i])),
                            "orientation": dict(zip("wxyz", q)),
                        }
                    }
                    h["frame_id"] = "world"
                m = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in m.items()}
                w.write_message(topic, schema, {"header": h, **m}, log_time=lt)
        w.finish()
    ref = raw(path)
    for topic in mine:
        assert [d for _, d in mine[topic]] == [d for _, d in ref[topic]], topic


def test_mcap_ros2_files_read_with_fast_and_generic_decoders(tmp_path):
    # Standard definitions written by mcap_ros2's own encoder: our fast path decodes them.
    topics = ros2_joint_topics()
    rec = read_recording(write_raw_ros2(tmp_path / "std.mcap", topics))
    np.testing.assert_array_equal(rec.joint_states.velocity[3], 10.0 + 3 + np.arange(J))
    np.testing.assert_array_equal(rec.joint_commands.kp[0], 30.0 + np.arange(J))
    np.testing.assert_allclose(rec.joint_states.time, 1.0 + 0.002 * np.arange(4), atol=1e-12)

    # A JointCommand definition with an extra field and another layout: generic decoder.
    text = (
        "std_msgs/Header header\nstring[] name\nfloat32 gain_scale\nfloat64[] position\n"
        "float64[] velocity\nfloat64[] effort\nfloat64[] kp\nfloat64[] kd\n"
        "================================================================================\n"
        "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
    )
    topics = ros2_joint_topics()
    name, _, msgs = topics["/joint_commands"]
    for _, m in msgs:
        m["gain_scale"] = 0.5
    topics["/joint_commands"] = (name, text, msgs)
    rec2 = read_recording(write_raw_ros2(tmp_path / "generic.mcap", topics))
    np.testing.assert_array_equal(rec2.joint_commands.kp, rec.joint_commands.kp)
    np.testing.assert_array_equal(rec2.joint_commands.position, rec.joint_commands.position)
    np.testing.assert_array_equal(rec2.joint_commands.time, rec.joint_commands.time)


def test_mcap_ros2_imu_and_pose_read(tmp_path):
    topics = ros2_joint_topics()
    imu, pose = [], []
    for i in range(3):
        t = 1_000_000_000 + i * 2_000_000
        imu.append(
            (
                t,
                {
                    "header": ros2_time(t),
                    "orientation": {"x": 0.1 * i, "y": 0.2, "z": 0.3, "w": 0.9},
                    "orientation_covariance": [0.0] * 9,
                    "angular_velocity": {"x": 1.0, "y": 2.0 + i, "z": 3.0},
                    "angular_velocity_covariance": [-1.0] + [0.0] * 8,
                    "linear_acceleration": {"x": 4.0, "y": 5.0, "z": 9.81 + i},
                    "linear_acceleration_covariance": [0.0] * 9,
                },
            )
        )
        pose.append(
            (
                t + 1,
                {
                    "header": ros2_time(t + 1),
                    "pose": {
                        "position": {"x": 1.0 + i, "y": 2.0, "z": 0.3},
                        "orientation": {"x": 0.0, "y": 0.0, "z": 0.6, "w": 0.8},
                    },
                },
            )
        )
    topics["/imu"] = ("sensor_msgs/msg/Imu", ROS2_SCHEMAS["sensor_msgs/msg/Imu"], imu)
    topics["/base_pose"] = (
        "geometry_msgs/msg/PoseStamped",
        ROS2_SCHEMAS["geometry_msgs/msg/PoseStamped"],
        pose,
    )
    rec = read_recording(write_raw_ros2(tmp_path / "imu.mcap", topics))
    np.testing.assert_array_equal(rec.imu.orientation[2], [0.9, 0.2, 0.2, 0.3])
    np.testing.assert_array_equal(rec.imu.angular_velocity[:, 1], [2.0, 3.0, 4.0])
    np.testing.assert_array_equal(rec.imu.linear_acceleration[1], [4.0, 5.0, 10.81])
    np.testing.assert_array_equal(rec.base_pose.position[:, 0], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(rec.base_pose.orientation[0], [0.8, 0.0, 0.0, 0.6])
    np.testing.assert_allclose(rec.base_pose.time, 1.0 + 1e-9 + 0.002 * np.arange(3), atol=1e-12)


def test_rosbag2_style_definitions_use_the_standard_layout():
    # rosbag2 embeds the .msg files verbatim: comments, constants, relative type names.
    from legged_lab.io.recording.schema import _CANONICAL_LAYOUTS, _ros2_layout

    joint_state = (
        "# This is a message that holds data to describe the state of a set of torque "
        "controlled joints.\n#\n# The state of each joint (revolute or prismatic) is defined by:\n"
        "#  * the position of the joint (rad or m),\n\nstd_msgs/Header header\n\n"
        "string[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n\n"
        "================================================================================\n"
        "MSG: std_msgs/Header\n# Standard metadata for higher-level stamped data types.\n"
        "# Two-integer timestamp that is expressed as seconds and nanoseconds.\n"
        "builtin_interfaces/Time stamp\n\n# Transform frame with which this data is associated.\n"
        "string frame_id\n\n"
        "================================================================================\n"
        "MSG: builtin_interfaces/Time\n# This message communicates ROS Time defined here:\n"
        "# The seconds component, valid over all int32 values.\nint32 sec\n\n"
        "# The nanoseconds component, valid in the range [0, 10e9).\nuint32 nanosec\n"
    )
    assert (
        _ros2_layout("sensor_msgs/msg/JointState", joint_state)
        == _CANONICAL_LAYOUTS["sensor_msgs/msg/JointState"]
    )
    pose = (
        "# A Pose with reference coordinate frame and timestamp\n\nstd_msgs/Header header\n"
        "Pose pose\n\n"
        "================================================================================\n"
        "MSG: geometry_msgs/Pose\n# A representation of pose in free space.\n"
        "Point position\nQuaternion orientation\n\n"
        "================================================================================\n"
        "MSG: geometry_msgs/Point\n# This contains the position of a point in free space\n"
        "float64 x\nfloat64 y\nfloat64 z\n\n"
        "================================================================================\n"
        "MSG: geometry_msgs/Quaternion\n# This represents an orientation in free space.\n\n"
        "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n\n"
        "================================================================================\n"
        "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
    )
    assert (
        _ros2_layout("geometry_msgs/msg/PoseStamped", pose)
        == _CANONICAL_LAYOUTS["geometry_msgs/msg/PoseStamped"]
    )
    # A constant does not change the layout; a swapped field order does.
    assert _ros2_layout("a/msg/B", "uint8 MODE_A=1\nfloat64 x\nfloat64 y") == _ros2_layout(
        "a/msg/B", "float64 x\nfloat64 y"
    )
    assert _ros2_layout("a/msg/B", "float64 y\nfloat64 x") != _ros2_layout("a/msg/B", "float64 x\nfloat64 y")


def test_ros2_nan_is_rejected(tmp_path):
    def edit(i, m):
        if i == 2:
            m["effort"][4] = float("nan")

    path = write_raw_ros2(tmp_path / "nan.mcap", ros2_joint_topics(js_edit=edit))
    expect_error(path, "topic /joint_states", "message 2", "field 'effort'", "NaN", "FR_thigh")


def test_ros2_wrong_message_type(tmp_path):
    topics = ros2_joint_topics()
    _, text, msgs = topics["/joint_states"]
    topics["/joint_states"] = ("sensor_msgs/msg/Temperature", text, msgs)
    expect_error(write_raw_ros2(tmp_path / "t.mcap", topics), "topic /joint_states", "JointState")
