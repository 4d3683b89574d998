"""legged_lab.io.recording: what the writer writes reads back exactly, and what the reader accepts
(docs/formats/recording.md)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter
from recording_files import (
    GOOD_META,
    NAMES,
    J,
    assert_same,
    default_topics,
    jc_msg,
    js_msg,
    make_recording,
    write_raw_json,
)

from legged_lab.io.recording import RecordingWriter, read_recording, write_recording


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


def test_write_recording_rejects_unsorted_times(tmp_path):
    rec = make_recording(T=5)
    rec.joint_commands.time[[1, 2]] = rec.joint_commands.time[[2, 1]]
    with pytest.raises(ValueError, match="/joint_commands: sample 2"):
        write_recording(tmp_path / "r.mcap", rec)
    assert not list(tmp_path.iterdir())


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


def test_fixed_base_metadata_parsed(tmp_path):
    meta = {**GOOD_META, "setup": "fixed_base", "base_pos": "0.1 -0.2 0.5", "base_quat": "1 0 0 0"}
    rec = read_recording(write_raw_json(tmp_path / "m.mcap", default_topics(), metadata=meta))
    np.testing.assert_array_equal(rec.base_pos, [0.1, -0.2, 0.5])
    np.testing.assert_array_equal(rec.base_quat, [1.0, 0.0, 0.0, 0.0])


def test_package_exports_every_public_name():
    import legged_lab.io
    import legged_lab.io.recording

    for module in (legged_lab.io.recording, legged_lab.io):
        for name in module.__all__:
            assert getattr(module, name) is not None, f"{module.__name__}.{name}"
    assert legged_lab.io.read_recording is legged_lab.io.recording.reader.read_recording
