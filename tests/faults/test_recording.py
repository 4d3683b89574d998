"""Recording reader faults: cut-off files, absurd lengths and stamps, joint names blamed on the
wrong topic."""

from __future__ import annotations

import struct
import warnings

import numpy as np
import pytest
from recordings import NAMES, joint_msg, make_recording, prefix_of, rechunk, write_json_topics

from legged_lab.io.recording import RecordingError, RecordingWriter, read_recording, write_recording

JS_FIELDS = ("position", "velocity", "effort")
JC_FIELDS = ("position", "velocity", "effort", "kp", "kd")


def _write_in_chunks(path, encoding: str, T: int = 100) -> None:
    """make_recording(T) in chunks of 4 KiB (~20 of them in JSON)."""
    write_recording(path.with_suffix(".one_chunk.mcap"), make_recording(T), encoding=encoding)
    rechunk(path.with_suffix(".one_chunk.mcap"), path)


@pytest.mark.parametrize("encoding", ["json", "ros2"])
def test_cut_off_file_recovers_its_complete_chunks(fault, tmp_path, encoding):
    """Cut a valid file at 80 offsets: each read with recover=True is a prefix of the original
    with a warning saying what was lost, or a RecordingError naming the file."""
    whole = tmp_path / "whole.mcap"
    _write_in_chunks(whole, encoding)
    original = read_recording(whole)
    data = whole.read_bytes()
    offsets = sorted(set(np.linspace(0, len(data) - 1, 60).astype(int).tolist()
                         + np.random.default_rng(1).integers(0, len(data), 20).tolist()))
    problems, recovered, refused = [], 0, 0
    for cut in offsets:
        part = tmp_path / f"cut_{cut}.mcap"
        part.write_bytes(data[:cut])
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                rec = read_recording(part, recover=True)
        except RecordingError as e:
            refused += 1
            if str(part) not in str(e):
                problems.append(f"cut {cut}: error does not name the file: {e}")
            continue
        except Exception as e:  # noqa: BLE001
            problems.append(f"cut {cut}: {type(e).__name__}: {e}")
            continue
        recovered += 1
        said = " ".join(str(w.message) for w in caught)
        if not prefix_of(rec, original):
            problems.append(f"cut {cut}: recovered values differ from the original's")
        elif "cut off" not in said or str(part) not in said:
            problems.append(f"cut {cut}: recovered without a warning naming the file: {said!r}")
    # Most cuts leave some complete chunks behind: the test must see recoveries, not only refusals.
    if recovered < len(offsets) // 2:
        problems.append(f"only {recovered} of {len(offsets)} cuts recovered anything")
    detail = f"{recovered} recovered, {refused} refused; " + "; ".join(problems[:5])
    fault.check(not problems, "silent_wrong" if recovered else "data_lost", detail)


def test_cut_off_file_without_recover_says_how_to_read_it(fault, tmp_path):
    whole = tmp_path / "whole.mcap"
    _write_in_chunks(whole, "json")
    part = tmp_path / "cut.mcap"
    part.write_bytes(whole.read_bytes()[: whole.stat().st_size // 2])
    fault.expect_error(lambda: read_recording(part), str(part), "cut off", "recover=True", "/joint_states: ")


def test_record_length_of_all_ones_is_refused(fault, tmp_path):
    path = tmp_path / "long.mcap"
    write_json_topics(path, {"/joint_states": [(10**9, joint_msg(10**9, NAMES, JS_FIELDS))],
                             "/joint_commands": [(10**9, joint_msg(10**9, NAMES, JC_FIELDS))]})
    data = bytearray(path.read_bytes())
    # the metadata record (opcode 0x0C) follows the header record, which starts at byte 8
    (header_len,) = struct.unpack_from("<Q", data, 9)
    at = 8 + 9 + header_len
    assert data[at] == 0x0C
    struct.pack_into("<Q", data, at + 1, 2**64 - 1)
    path.write_bytes(bytes(data))
    fault.expect_error(lambda: read_recording(path), str(path), f"record at byte {at}", "claims", "at most")


def test_stamp_a_billion_seconds_late_is_refused(fault, tmp_path):
    path = tmp_path / "late.mcap"
    ns = [10**9 + i * 2_000_000 for i in range(5)]
    late = ns[:4] + [ns[4] + 10**18]  # the last /joint_states message 1e9 s late
    write_json_topics(path, {"/joint_states": [(t, joint_msg(t, NAMES, JS_FIELDS)) for t in late],
                             "/joint_commands": [(t, joint_msg(t, NAMES, JC_FIELDS)) for t in ns]})
    fault.expect_error(lambda: read_recording(path), str(path), "topic /joint_states", "message 4",
                       "header.stamp", "plausible")


def test_topic_on_another_clock_is_refused(fault, tmp_path):
    path = tmp_path / "clock.mcap"
    ns = [10**9 + i * 2_000_000 for i in range(5)]
    shifted = [t + 10**18 for t in ns]
    write_json_topics(path, {"/joint_states": [(t, joint_msg(t, NAMES, JS_FIELDS)) for t in ns],
                             "/joint_commands": [(t, joint_msg(t, NAMES, JC_FIELDS)) for t in shifted]})
    fault.expect_error(lambda: read_recording(path), str(path), "topic /joint_commands", "message 0",
                       "one clock")


def test_wrong_joint_names_only_in_joint_states_are_placed_there(fault, tmp_path):
    path = tmp_path / "names.mcap"
    wrong = [n.replace("FL_calf", "FL_knee") for n in NAMES]
    ns = [10**9 + i * 2_000_000 for i in range(3)]
    write_json_topics(path, {"/joint_states": [(t, joint_msg(t, wrong, JS_FIELDS)) for t in ns],
                             "/joint_commands": [(t, joint_msg(t, NAMES, JC_FIELDS)) for t in ns]})
    fault.expect_error(lambda: read_recording(path), str(path), "topic /joint_states, message 0",
                       "FL_knee", "/joint_commands message 0")


def test_writer_that_never_closes_leaves_its_flushed_chunks(fault, tmp_path):
    """The file as a killed writer leaves it: copied while the writer is still open."""
    rec = make_recording(60)
    path, left = tmp_path / "open.mcap", tmp_path / "left.mcap"
    js = rec.joint_states
    jc = rec.joint_commands
    try:
        w = RecordingWriter(path, rec.robot, rec.setup, rec.joint_names, flush_every_s=0.02)
    except TypeError as e:
        fault.record("data_lost", f"no periodic flush: {e}")
    for i in range(60):
        w.joint_commands(jc.time[i], jc.position[i], jc.velocity[i], jc.effort[i], jc.kp[i], jc.kd[i])
        w.joint_states(js.time[i], js.position[i], js.velocity[i], js.effort[i])
    left.write_bytes(path.read_bytes())
    w.close()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = read_recording(left, recover=True)
    n = len(got.joint_states.time)
    ok = (n >= 40 and np.array_equal(got.joint_states.position, js.position[:n])
          and np.array_equal(got.joint_commands.kp, jc.kp[: len(got.joint_commands.time)])
          and any("cut off" in str(c.message) for c in caught))
    fault.check(ok, "data_lost", f"{n} of 60 states left by an unclosed writer")
