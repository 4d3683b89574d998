"""Recordings for the tests of legged_lab.io.recording: our writer's, and raw ones.

Well-formed files come from our writer; malformed ones are built with the raw ``mcap`` writer
(and ``mcap_ros2`` for CDR), so the reader is tested on bytes it did not produce itself.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from mcap.writer import Writer as McapWriter
from mcap_ros2.writer import Writer as Ros2Writer

from legged_lab.io.recording import (
    ROS2_SCHEMAS,
    BasePoses,
    ImuSamples,
    JointCommands,
    JointStates,
    Recording,
    RecordingError,
    read_recording,
)

NAMES = ["FL_hip", "FL_thigh", "FL_calf", "FR_hip", "FR_thigh", "FR_calf"]
J = len(NAMES)
GOOD_META = {"format_version": "1", "robot": "go1", "setup": "floating_base", "control": "joint_pd"}


def make_recording(T: int = 50, seed: int = 0, setup: str = "floating_base") -> Recording:
    """A recording with every topic, random float64 values and a clock that starts at 12.5 s."""
    rng = np.random.default_rng(seed)

    def r(*shape):
        return rng.standard_normal(shape) * 10.0 ** rng.integers(-6, 6, size=shape)

    t = 12.5 + 0.002 * np.arange(T)
    quat = r(T, 4)
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    fixed = setup == "fixed_base"
    return Recording(
        robot="go1",
        setup=setup,
        control="joint_pd",
        joint_names=list(NAMES),
        joint_states=JointStates(t, r(T, J), r(T, J), r(T, J)),
        joint_commands=JointCommands(t + 0.001, r(T, J), r(T, J), r(T, J), r(T, J), r(T, J)),
        imu=None if fixed else ImuSamples(t + 0.0003, quat, r(T, 3), r(T, 3)),
        base_pose=None if fixed else BasePoses(t[::2] + 0.0001, r((T + 1) // 2, 3), quat[::2]),
        base_pos=np.array([0.1, -0.2, 0.55]) if fixed else None,
        base_quat=np.array([0.6, 0.0, 0.8, 0.0]) if fixed else None,
        description="unit test; with ünïcode",
    )


def assert_same(a: Recording, b: Recording, perm: list[int] | None = None) -> None:
    """Exact equality of values (float64), times to 1 ns, columns of b permuted by perm."""
    p = slice(None) if perm is None else perm
    for topic, fields in (
        ("joint_states", ("position", "velocity", "effort")),
        ("joint_commands", ("position", "velocity", "effort", "kp", "kd")),
    ):
        ta, tb = getattr(a, topic), getattr(b, topic)
        np.testing.assert_allclose(ta.time, tb.time, rtol=0, atol=1e-9)
        for f in fields:
            assert getattr(ta, f).dtype == np.float64
            np.testing.assert_array_equal(getattr(ta, f), getattr(tb, f)[:, p])
    for topic, fields in (
        ("imu", ("orientation", "angular_velocity", "linear_acceleration")),
        ("base_pose", ("position", "orientation")),
    ):
        ta, tb = getattr(a, topic), getattr(b, topic)
        assert (ta is None) == (tb is None)
        if ta is not None:
            np.testing.assert_allclose(ta.time, tb.time, rtol=0, atol=1e-9)
            for f in fields:
                np.testing.assert_array_equal(getattr(ta, f), getattr(tb, f))


def stamp(t_ns: int) -> dict:
    return {"stamp": {"sec": t_ns // 10**9, "nanosec": t_ns % 10**9}}


def js_msg(t_ns: int, names=NAMES, k: float = 0.0, header: bool = True) -> dict:
    n = len(names)
    m = {
        "name": list(names),
        "position": [k + i for i in range(n)],
        "velocity": [k + 10 + i for i in range(n)],
        "effort": [k + 20 + i for i in range(n)],
    }
    if header:
        m["header"] = stamp(t_ns)
    return m


def jc_msg(t_ns: int, names=NAMES, k: float = 0.0, header: bool = True) -> dict:
    m = js_msg(t_ns, names, k, header)
    n = len(names)
    m["kp"] = [30.0 + i for i in range(n)]
    m["kd"] = [0.5 + i for i in range(n)]
    return m


def default_topics(n: int = 5) -> dict[str, list]:
    return {
        "/joint_states": [(i * 2_000_000, js_msg(i * 2_000_000, k=i)) for i in range(n)],
        "/joint_commands": [(i * 2_000_000, jc_msg(i * 2_000_000, k=i)) for i in range(n)],
    }


def write_raw_json(path, topics: dict[str, list], metadata: dict | None = GOOD_META) -> str:
    """topics: {topic: [(log_time ns, dict or raw bytes payload)]}, written in time order."""
    with open(path, "wb") as f:
        w = McapWriter(f)
        w.start(profile="", library="test")
        if metadata is not None:
            w.add_metadata("legged_lab.recording", metadata)
        channels = {}
        for topic in topics:
            sid = w.register_schema(topic, "jsonschema", b"{}")
            channels[topic] = w.register_channel(topic, "json", sid)
        items = sorted(
            ((lt, topic, payload) for topic, msgs in topics.items() for lt, payload in msgs),
            key=lambda x: x[0],
        )
        for lt, topic, payload in items:
            data = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
            w.add_message(channels[topic], log_time=lt, data=data, publish_time=lt)
        w.finish()
    return str(path)


def ros2_time(t_ns: int) -> dict:
    return {"stamp": {"sec": t_ns // 10**9, "nanosec": t_ns % 10**9}, "frame_id": ""}


def write_raw_ros2(path, topics: dict[str, tuple[str, str, list]], metadata=GOOD_META) -> str:
    """topics: {topic: (type name, ros2msg text, [(log_time, message dict)])}, via mcap_ros2."""
    with open(path, "wb") as f:
        w = Ros2Writer(f)
        w.add_metadata("legged_lab.recording", metadata)
        for topic, (type_name, text, msgs) in topics.items():
            schema = w.register_msgdef(type_name, text)
            for lt, m in msgs:
                w.write_message(topic, schema, m, log_time=lt)
        w.finish()
    return str(path)


def ros2_joint_topics(n: int = 4, js_edit=None) -> dict:
    js, jc = [], []
    for i in range(n):
        t = 1_000_000_000 + i * 2_000_000
        m = js_msg(t, k=i)
        m["header"] = ros2_time(t)
        if js_edit:
            js_edit(i, m)
        js.append((t, m))
        c = jc_msg(t, k=i)
        c["header"] = ros2_time(t)
        jc.append((t, c))
    return {
        "/joint_states": (
            "sensor_msgs/msg/JointState",
            ROS2_SCHEMAS["sensor_msgs/msg/JointState"],
            js,
        ),
        "/joint_commands": (
            "legged_lab_msgs/msg/JointCommand",
            ROS2_SCHEMAS["legged_lab_msgs/msg/JointCommand"],
            jc,
        ),
    }


def expect_error(path, *parts: str, **kw) -> RecordingError:
    with pytest.raises(RecordingError) as info:
        read_recording(path, **kw)
    text = str(info.value)
    for part in parts:
        assert part in text, f"{part!r} not in {text!r}"
    return info.value
