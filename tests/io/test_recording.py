"""Tests of legged_lab.io.recording against the recording format (docs/formats/recording.md).

Well-formed files come from our writer; malformed ones are built with the raw ``mcap`` writer
(and ``mcap_ros2`` for CDR), so the reader is tested on bytes it did not produce itself.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer

from legged_lab.io.recording import (
    ROS2_SCHEMAS,
    BasePoses,
    ImuSamples,
    JointCommands,
    JointStates,
    Recording,
    RecordingError,
    RecordingWriter,
    read_recording,
    write_recording,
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


# --------------------------------------------------------------------------------------------
# Raw file builders
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# Round trips
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("encoding", ["json", "ros2"])
@pytest.mark.parametrize("setup", ["floating_base", "fixed_base"])
def test_round_trip_exact(tmp_path, encoding, setup):
    rec = make_recording(setup=setup)
    path = tmp_path / f"rec_{encoding}.mcap"
    write_recording(path, rec, encoding=encoding)
    back = read_recording(path)
    assert_same(back, rec)
    assert back.joint_names == NAMES
    assert (back.robot, back.setup, back.control) == ("go1", setup, "joint_pd")
    assert back.description == rec.description
    assert back.path == str(path) and back.skipped_messages == 0
    if setup == "fixed_base":
        np.testing.assert_array_equal(back.base_pos, rec.base_pos)
        np.testing.assert_array_equal(back.base_quat, rec.base_quat)
    else:
        assert back.base_pos is None and back.base_quat is None
    with open(path, "rb") as f:
        r = make_reader(f)
        assert r.get_header().profile == ("ros2" if encoding == "ros2" else "")
        summary = r.get_summary()
        want = ("ros2msg", "cdr") if encoding == "ros2" else ("jsonschema", "json")
        for ch in summary.channels.values():
            assert (summary.schemas[ch.schema_id].encoding, ch.message_encoding) == want


@pytest.mark.parametrize("encoding", ["json", "ros2"])
def test_round_trip_reorders_by_joint_names(tmp_path, encoding):
    rec = make_recording()
    path = tmp_path / "rec.mcap"
    write_recording(path, rec, encoding=encoding)
    order = [3, 0, 5, 1, 4, 2]
    back = read_recording(path, joint_names=[NAMES[i] for i in order])
    assert back.joint_names == [NAMES[i] for i in order]
    assert_same(back, rec, perm=order)


def test_messages_in_other_joint_order_are_mapped_by_name(tmp_path):
    # Every message lists the joints in its own order (two different orders, alternating).
    orders = [list(reversed(NAMES)), NAMES[2:] + NAMES[:2]]
    topics = {"/joint_states": [], "/joint_commands": []}
    for i in range(6):
        t = i * 1_000_000
        names = orders[i % 2]
        for topic, make in (("/joint_states", js_msg), ("/joint_commands", jc_msg)):
            m = make(t, names=names)
            # value of joint j = 100 * (its index in NAMES) + field offset + i
            for f in ("position", "velocity", "effort", "kp", "kd"):
                if f in m:
                    off = {"position": 0, "velocity": 1, "effort": 2, "kp": 3, "kd": 4}[f]
                    m[f] = [100.0 * NAMES.index(n) + off + i for n in names]
            topics[topic].append((t, m))
    path = write_raw_json(tmp_path / "order.mcap", topics)
    for joint_names in (NAMES, NAMES[::-1]):
        rec = read_recording(path, joint_names=joint_names)
        col = np.array([100.0 * NAMES.index(n) for n in joint_names])
        i = np.arange(6)[:, None]
        np.testing.assert_array_equal(rec.joint_states.position, col + 0 + i)
        np.testing.assert_array_equal(rec.joint_states.effort, col + 2 + i)
        np.testing.assert_array_equal(rec.joint_commands.kp, col + 3 + i)
        np.testing.assert_array_equal(rec.joint_commands.kd, col + 4 + i)
    # Without joint_names, the first /joint_states message defines the order.
    assert read_recording(path).joint_names == orders[0]


def test_time_from_header_else_log_time(tmp_path):
    topics = {
        # header present: it wins over a log_time that disagrees
        "/joint_states": [(5_000 + i, js_msg(2_000_000_000 + i * 250_000_000, k=i)) for i in range(4)],
        # no header: the log_time is the time
        "/joint_commands": [(7_000_000_000 + i * 1_500_000, jc_msg(0, k=i, header=False)) for i in range(4)],
    }
    rec = read_recording(write_raw_json(tmp_path / "t.mcap", topics))
    np.testing.assert_allclose(rec.joint_states.time, 2.0 + 0.25 * np.arange(4), atol=1e-12)
    np.testing.assert_allclose(rec.joint_commands.time, 7.0 + 0.0015 * np.arange(4), atol=1e-12)


def test_large_epoch_times_keep_sub_microsecond_resolution(tmp_path):
    t0 = 1_700_000_000_250_000_000
    topics = {
        "/joint_states": [(t0 + i * 2_000_000, js_msg(t0 + i * 2_000_000, k=i)) for i in range(3)],
        "/joint_commands": [(t0 + i * 2_000_000, jc_msg(t0 + i * 2_000_000)) for i in range(3)],
    }
    rec = read_recording(write_raw_json(tmp_path / "epoch.mcap", topics))
    np.testing.assert_allclose(np.diff(rec.joint_states.time), 0.002, atol=1e-6)
    assert rec.joint_states.time[0] == pytest.approx(1_700_000_000.25, abs=1e-6)


def test_streaming_writer_and_other_topics_ignored(tmp_path):
    path = tmp_path / "stream.mcap"
    with RecordingWriter(path, "go1", "floating_base", NAMES, encoding="ros2") as w:
        for i in range(3):
            t = 0.5 + 0.002 * i
            w.joint_commands(t, np.ones(J), np.zeros(J), np.zeros(J), np.full(J, 20.0), np.ones(J))
            w.joint_states(t, np.arange(J) * 0.1, np.zeros(J), np.ones(J))
            w.imu(t, [1.0, 0.0, 0.0, 0.0], [0.1, 0.2, 0.3], [0.0, 0.0, 9.81])
        w.base_pose(0.5, [1.0, 2.0, 0.3], [0.0, 1.0, 0.0, 0.0])
        with pytest.raises(ValueError, match="not after"):
            w.joint_states(0.5, np.zeros(J), np.zeros(J), np.zeros(J))
        with pytest.raises(ValueError, match="NaN"):
            w.joint_states(9.0, np.full(J, np.nan), np.zeros(J), np.zeros(J))
        with pytest.raises(ValueError, match="shape"):
            w.joint_states(9.0, np.zeros(J + 1), np.zeros(J), np.zeros(J))
    rec = read_recording(path)
    np.testing.assert_allclose(rec.joint_states.time, [0.5, 0.502, 0.504], atol=1e-12)
    np.testing.assert_array_equal(rec.imu.orientation[0], [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(rec.imu.linear_acceleration[2], [0.0, 0.0, 9.81])
    np.testing.assert_array_equal(rec.base_pose.orientation, [[0.0, 1.0, 0.0, 0.0]])
    np.testing.assert_array_equal(rec.base_pose.position, [[1.0, 2.0, 0.3]])
    with pytest.raises(ValueError, match="base_pos"):
        RecordingWriter(tmp_path / "x.mcap", "go1", "fixed_base", NAMES)

    # A file may carry other topics (e.g. /tf); the reader ignores them.
    topics = default_topics()
    topics["/tf"] = [(0, {"anything": 1})]
    assert len(read_recording(write_raw_json(tmp_path / "tf.mcap", topics)).joint_states.time) == 5


def test_write_recording_is_atomic_on_error(tmp_path):
    rec = make_recording(T=5)
    path = tmp_path / "rec.mcap"
    write_recording(path, rec)
    before = path.read_bytes()
    rec.joint_states.position[3, 2] = np.nan
    with pytest.raises(ValueError, match="sample 3"):
        write_recording(path, rec)
    assert path.read_bytes() == before  # the old file is untouched, no temp file is left
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec.mcap"]


# --------------------------------------------------------------------------------------------
# ROS 2 codec: our fast CDR path against the mcap_ros2 reference implementation
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# Malformed files
# --------------------------------------------------------------------------------------------


def edited(index: int, topic: str, edit) -> dict:
    topics = default_topics()
    lt, m = topics[topic][index]
    edit(m)
    return topics


MALFORMED = {
    # name: (topic, message index, field, edit of that message, words in the error)
    "nan": ("/joint_states", 3, "position", lambda m: m["position"].__setitem__(1, float("nan")), "NaN"),
    "inf": ("/joint_commands", 2, "kd", lambda m: m["kd"].__setitem__(0, float("inf")), "inf"),
    "null": ("/joint_states", 1, "velocity", lambda m: m["velocity"].__setitem__(2, None), "null"),
    "string number": ("/joint_commands", 4, "kp", lambda m: m["kp"].__setitem__(0, "3.0"), "string"),
    "bool": ("/joint_states", 0, "effort", lambda m: m["effort"].__setitem__(0, True), "boolean"),
    "missing field": ("/joint_states", 2, "velocity", lambda m: m.pop("velocity"), "missing"),
    "missing kp": ("/joint_commands", 1, "kp", lambda m: m.pop("kp"), "missing"),
    "missing name": ("/joint_commands", 3, "name", lambda m: m.pop("name"), "missing"),
    "unknown joint": (
        "/joint_commands",
        2,
        "name",
        lambda m: m["name"].__setitem__(0, "tail"),
        "unknown joint",
    ),
    "missing joint": (
        "/joint_states",
        4,
        "name",
        lambda m: [m[k].pop() for k in ("name", "position", "velocity", "effort")],
        "FR_calf",
    ),
    "duplicate joint": (
        "/joint_states",
        1,
        "name",
        lambda m: m["name"].__setitem__(1, "FL_hip"),
        "twice",
    ),
    "unequal lengths": (
        "/joint_commands",
        3,
        "velocity",
        lambda m: m["velocity"].append(1.0),
        "equal length",
    ),
    "not a list": ("/joint_states", 2, "position", lambda m: m.__setitem__("position", 1.0), "list"),
    "equal time": (
        "/joint_states",
        3,
        "header.stamp",
        lambda m: m.__setitem__("header", stamp(2 * 2_000_000)),
        "strictly increasing",
    ),
    "earlier time": (
        "/joint_commands",
        1,
        "header.stamp",
        lambda m: m.__setitem__("header", stamp(0)),
        "strictly increasing",
    ),
    "bad nanosec": (
        "/joint_states",
        2,
        "header.stamp.nanosec",
        lambda m: m["header"]["stamp"].__setitem__("nanosec", 2_000_000_000),
        "nanosec",
    ),
    "float sec": (
        "/joint_states",
        2,
        "header.stamp.sec",
        lambda m: m["header"]["stamp"].__setitem__("sec", 0.5),
        "integer",
    ),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_message_names_topic_index_field(tmp_path, case):
    topic, index, field, edit, words = MALFORMED[case]
    path = write_raw_json(tmp_path / "bad.mcap", edited(index, topic, edit))
    err = expect_error(path, str(path), f"topic {topic}", f"message {index}", f"field '{field}'")
    assert words in str(err)
    assert (err.topic, err.index, err.field) == (topic, index, field)
    assert "expected" in str(err)
    # The same file with skip_bad loses exactly that message, with a warning.
    with pytest.warns(UserWarning, match="skipped 1 bad message"):
        rec = read_recording(path, skip_bad=True)
    assert rec.skipped_messages == 1
    arr = rec.joint_states if topic == "/joint_states" else rec.joint_commands
    assert len(arr.time) == 4


def test_log_time_must_increase_without_header(tmp_path):
    topics = default_topics()
    topics["/joint_commands"] = [(lt, jc_msg(0, header=False)) for lt in (10, 20, 20, 30)]
    expect_error(
        write_raw_json(tmp_path / "lt.mcap", topics),
        "topic /joint_commands",
        "message 2",
        "field 'log_time'",
        "strictly increasing",
    )


def test_unknown_joint_against_given_joint_names(tmp_path):
    path = write_raw_json(tmp_path / "ok.mcap", default_topics())
    expect_error(
        path,
        "topic /joint_states",
        "message 0",
        "field 'name'",
        "unknown joint",
        "FL_hip",
        joint_names=["FL_hip_renamed"] + NAMES[1:],
    )
    expect_error(
        path,
        "message 0",
        "field 'name'",
        "does not name",
        "extra_joint",
        joint_names=NAMES + ["extra_joint"],
    )


def test_first_error_in_file_order_is_reported(tmp_path):
    topics = default_topics()
    topics["/joint_states"][1][1]["effort"][0] = float("nan")  # value error, message 1
    topics["/joint_states"][3][1].pop("velocity")  # structural error, message 3
    expect_error(write_raw_json(tmp_path / "two.mcap", topics), "message 1", "field 'effort'")


def test_imu_and_base_pose_errors(tmp_path):
    topics = default_topics()
    imu = {
        "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
        "angular_velocity": {"x": 0.0, "y": 0.0, "z": 0.0},
        "linear_acceleration": {"x": 0.0, "y": 0.0, "z": 9.8},
    }
    topics["/imu"] = [(i, dict(imu, header=stamp(i))) for i in range(1, 4)]
    topics["/imu"][1] = (2, {"header": stamp(2), "orientation": imu["orientation"]})
    expect_error(
        write_raw_json(tmp_path / "imu.mcap", topics),
        "topic /imu",
        "message 1",
        "field 'angular_velocity'",
        "missing",
    )
    pose = {"position": {"x": 1.0, "y": 2.0, "z": float("nan")}, "orientation": imu["orientation"]}
    topics = default_topics()
    topics["/base_pose"] = [(5, dict(pose, header=stamp(5)))]
    expect_error(
        write_raw_json(tmp_path / "pose.mcap", topics),
        "topic /base_pose",
        "message 0",
        "field 'position.z'",
        "NaN",
    )
    # Without header the pose uses log_time, and xyzw on disk becomes wxyz in memory.
    pose["position"]["z"] = 3.0
    pose["orientation"] = {"x": 0.1, "y": 0.2, "z": 0.3, "w": 0.9}
    topics["/base_pose"] = [(5, pose)]
    rec = read_recording(write_raw_json(tmp_path / "pose2.mcap", topics))
    np.testing.assert_array_equal(rec.base_pose.orientation, [[0.9, 0.1, 0.2, 0.3]])
    np.testing.assert_array_equal(rec.base_pose.time, [5e-9])


def test_invalid_json_payload(tmp_path):
    topics = default_topics()
    topics["/joint_states"][2] = (topics["/joint_states"][2][0], b'{"name": [')
    expect_error(
        write_raw_json(tmp_path / "j.mcap", topics),
        "topic /joint_states",
        "message 2",
        "field '<payload>'",
        "not valid JSON",
    )


@pytest.mark.parametrize(
    "metadata, words",
    [
        (None, ["missing metadata record 'legged_lab.recording'"]),
        ({k: v for k, v in GOOD_META.items() if k != "robot"}, ["key 'robot'", "missing required"]),
        (
            {k: v for k, v in GOOD_META.items() if k != "format_version"},
            ["key 'format_version'", "missing required"],
        ),
        ({**GOOD_META, "format_version": "2"}, ["key 'format_version'", "'1'"]),
        ({**GOOD_META, "setup": "welded"}, ["key 'setup'", "fixed_base"]),
        ({**GOOD_META, "control": "torque"}, ["key 'control'", "joint_pd"]),
        ({**GOOD_META, "setup": "fixed_base"}, ["key 'base_pos'", "missing required", "x y z"]),
        (
            {**GOOD_META, "setup": "fixed_base", "base_pos": "0 0 0.5"},
            ["key 'base_quat'", "missing required"],
        ),
        (
            {**GOOD_META, "setup": "fixed_base", "base_pos": "0 0", "base_quat": "1 0 0 0"},
            ["key 'base_pos'", "3 finite numbers"],
        ),
        (
            {**GOOD_META, "setup": "fixed_base", "base_pos": "0 0 1", "base_quat": "2 0 0 0"},
            ["key 'base_quat'", "unit quaternion"],
        ),
    ],
)
def test_bad_metadata(tmp_path, metadata, words):
    path = write_raw_json(tmp_path / "m.mcap", default_topics(), metadata=metadata)
    expect_error(path, str(path), *words)


def test_fixed_base_metadata_parsed(tmp_path):
    meta = {**GOOD_META, "setup": "fixed_base", "base_pos": "0.1 -0.2 0.5", "base_quat": "1 0 0 0"}
    rec = read_recording(write_raw_json(tmp_path / "m.mcap", default_topics(), metadata=meta))
    np.testing.assert_array_equal(rec.base_pos, [0.1, -0.2, 0.5])
    np.testing.assert_array_equal(rec.base_quat, [1.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("topic", ["/joint_states", "/joint_commands"])
def test_missing_required_topic(tmp_path, topic):
    topics = default_topics()
    del topics[topic]
    path = write_raw_json(tmp_path / "t.mcap", topics)
    expect_error(path, str(path), f"topic {topic}", "required topic is missing")
    topics[topic] = []  # a channel without messages is no better
    expect_error(write_raw_json(tmp_path / "t2.mcap", topics), f"topic {topic}", "no messages")


def test_not_an_mcap_file_and_missing_file(tmp_path):
    path = tmp_path / "notes.mcap"
    path.write_text("hello, this is not MCAP\n")
    expect_error(path, str(path), "not an MCAP file")
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    expect_error(empty, str(empty), "not an MCAP file")
    expect_error(tmp_path / "nope.mcap", "nope.mcap", "no such file")
    expect_error(tmp_path, str(tmp_path), "not a regular file")


def test_truncated_and_corrupt_files(tmp_path):
    good = write_raw_json(tmp_path / "good.mcap", default_topics())
    data = open(good, "rb").read()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    expect_error(cut, str(cut), "truncated")
    # Flip bytes inside the (compressed) chunk body.
    bad = bytearray(data)
    i = data.index(b"zstd") + 20
    bad[i : i + 8] = b"\xff" * 8
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(bytes(bad))
    expect_error(broken, str(broken), "corrupt")


def test_unsupported_encoding(tmp_path):
    path = tmp_path / "proto.mcap"
    with open(path, "wb") as f:
        w = McapWriter(f)
        w.start()
        w.add_metadata("legged_lab.recording", GOOD_META)
        sid = w.register_schema("JointState", "protobuf", b"\x00")
        cid = w.register_channel("/joint_states", "protobuf", sid)
        w.add_message(cid, log_time=1, data=b"\x00", publish_time=1)
        w.finish()
    expect_error(path, "topic /joint_states", "unsupported message encoding 'protobuf'")


def test_skip_bad_counts_every_bad_message(tmp_path):
    topics = default_topics(n=8)
    topics["/joint_states"][1][1]["position"][0] = float("nan")
    topics["/joint_states"][4][1]["name"][2] = "tail"
    topics["/joint_commands"][6][1].pop("kd")
    topics["/joint_commands"][7] = (topics["/joint_commands"][7][0], b"not json")
    path = write_raw_json(tmp_path / "skip.mcap", topics)
    with pytest.raises(RecordingError):
        read_recording(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec = read_recording(path, skip_bad=True)
    assert rec.skipped_messages == 4
    assert len(caught) == 1 and "skipped 4 bad message(s)" in str(caught[0].message)
    assert "/joint_states: 2" in str(caught[0].message)
    np.testing.assert_array_equal(rec.joint_states.position[:, 0], [0.0, 2.0, 3.0, 5.0, 6.0, 7.0])
    assert len(rec.joint_commands.time) == 6
    # If every message of a required topic is bad, skipping cannot help.
    topics = default_topics(n=2)
    for _, m in topics["/joint_commands"]:
        m["kp"][0] = float("nan")
    with pytest.warns(UserWarning), pytest.raises(RecordingError, match="all 2 messages"):
        read_recording(write_raw_json(tmp_path / "all.mcap", topics), skip_bad=True)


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


def test_schemaless_json_channel_is_accepted(tmp_path):
    path = tmp_path / "nosch.mcap"
    with open(path, "wb") as f:
        w = McapWriter(f)
        w.start()
        w.add_metadata("legged_lab.recording", GOOD_META)
        for topic, make in (("/joint_states", js_msg), ("/joint_commands", jc_msg)):
            cid = w.register_channel(topic, "json", 0)
            for i in range(3):
                t = (i + 1) * 1_000_000
                w.add_message(cid, log_time=t, data=json.dumps(make(t, k=i)).encode(), publish_time=t)
        w.finish()
    rec = read_recording(path)
    np.testing.assert_array_equal(rec.joint_commands.kd[2], 0.5 + np.arange(J))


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


def test_write_recording_rejects_unsorted_times(tmp_path):
    rec = make_recording(T=5)
    rec.joint_commands.time[[1, 2]] = rec.joint_commands.time[[2, 1]]
    with pytest.raises(ValueError, match="/joint_commands: sample 2"):
        write_recording(tmp_path / "r.mcap", rec)
    assert not list(tmp_path.iterdir())


def test_package_exports_every_public_name():
    import legged_lab.io
    import legged_lab.io.recording

    for module in (legged_lab.io.recording, legged_lab.io):
        for name in module.__all__:
            assert getattr(module, name) is not None, f"{module.__name__}.{name}"
    assert legged_lab.io.read_recording is legged_lab.io.recording.reader.read_recording
