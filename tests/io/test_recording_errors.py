"""legged_lab.io.recording: malformed files raise a RecordingError that names the file, topic,
message index and field; ``skip_bad`` drops bad messages and counts them."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from mcap.writer import Writer as McapWriter
from recording_files import (
    GOOD_META,
    NAMES,
    default_topics,
    expect_error,
    jc_msg,
    stamp,
    write_raw_json,
)

from legged_lab.io.recording import RecordingError, read_recording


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
