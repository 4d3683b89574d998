"""``read_recording``: scan the file, check it against the format, return a :class:`Recording`.

The reader decodes each message into plain Python lists, checks its structure, and converts
each field to NumPy in one ``np.array`` call, checking values (types, NaN, inf) vectorised.
Then the times are checked for plausibility (:data:`MAX_GAP_S`). A file that was cut off is
refused, or with ``recover=True`` read up to its last complete chunk with a warning.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from legged_lab.io.recording.codec import _Codec, _make_codec
from legged_lab.io.recording.data import BasePoses, ImuSamples, JointCommands, JointStates, Recording
from legged_lab.io.recording.errors import RecordingError, _describe, _MsgError
from legged_lab.io.recording.mcap_scan import _McapScan
from legged_lab.io.recording.metadata import _parse_metadata
from legged_lab.io.recording.spec import _JOINT_FIELDS, _REQUIRED_TOPICS, _VECTOR_PATHS, TOPIC_TYPES
from legged_lab.io.recording.validate import (
    _EXTRACTORS,
    _FINITE,
    _SEQ_TYPES,
    _explain_joint_msg,
    _fmt_ns,
    _ns_to_seconds,
    _stamp_ns,
    _to_array,
)


def _increasing_stamp_ns(msg: dict, log_time: int, last: int | None) -> int:
    """The message's stamp (ns), which must come after the topic's previous one (``last``)."""
    t, tfield = _stamp_ns(msg, log_time)
    if last is not None and t <= last:
        raise _MsgError(tfield, f"time {_fmt_ns(t)} is not after the previous message's {_fmt_ns(last)}",
                        "strictly increasing time within a topic")
    return t


class _Reader:
    """State of one read_recording call."""

    def __init__(self, path: str, joint_names: list[str] | None, skip_bad: bool):
        self.path = path
        self.skip_bad = skip_bad
        self.joint_names = None if joint_names is None else list(joint_names)
        self.joint_index = None if joint_names is None else {n: i for i, n in enumerate(self.joint_names)}
        self.codecs: dict[int, _Codec] = {}
        self.skipped: dict[str, int] = {}
        self.first_skipped: RecordingError | None = None
        self.pending: RecordingError | None = None
        # name tuple -> (permutation id); perms[pid][k] = index in the message of joint k
        self.perm_ids: dict[tuple, int] = {}
        self.perms: list[list[int]] = []
        self.perm_names: list[tuple] = []
        self.order_from: tuple[str, int] | None = None  # the message that set joint_names, if one did
        self.kept: dict[str, np.ndarray] = {}  # topic -> (T,) file indices of the messages returned

    # -- bad messages --------------------------------------------------------------------

    def error(self, topic: str, index: int, field: str, problem: str, expected: str | None):
        return RecordingError(
            problem, path=self.path, topic=topic, index=index, field=field, expected=expected
        )

    def bad(self, topic: str, index: int, err: _MsgError) -> bool:
        """Record a bad message; True means stop reading the topic (and raise later)."""
        rec_err = self.error(topic, index, err.field, err.problem, err.expected)
        if self.skip_bad:
            self.skipped[topic] = self.skipped.get(topic, 0) + 1
            if self.first_skipped is None:
                self.first_skipped = rec_err
            return False
        self.pending = rec_err
        return True

    def finish_values(
        self, topic: str, indices: list[int], bad_rows: dict[int, RecordingError]
    ) -> np.ndarray | None:
        """Raise the earliest error, or return the row mask of good rows (None: all good)."""
        if bad_rows and not self.skip_bad:
            raise bad_rows[min(bad_rows)]
        if self.pending is not None:
            raise self.pending
        if not bad_rows:
            return None
        keep = np.ones(len(indices), dtype=bool)
        for r, err in sorted(bad_rows.items()):
            keep[r] = False
            self.skipped[topic] = self.skipped.get(topic, 0) + 1
            if self.first_skipped is None:
                self.first_skipped = err
        return keep

    # -- joint names ---------------------------------------------------------------------

    def perm_id(self, names: Any, topic: str, index: int, first: bool) -> int:
        """Map a message's name list to the model's joint order (cached per distinct list).

        ``first``: no earlier message of ``topic`` was good, so a mismatch with the order another
        topic set may be that topic's fault.
        """
        try:
            key = tuple(names)
            pid = self.perm_ids.get(key)
        except TypeError:  # unhashable entries, e.g. a list inside the name list
            pid, key = None, None
        if pid is not None:
            return pid
        for i, n in enumerate(names):
            if type(n) is not str:
                raise _MsgError("name", f"entry {i} is {_describe(n)}", "joint names as strings")
        seen = set()
        for n in names:
            if n in seen:
                raise _MsgError("name", f"names joint '{n}' twice", "each joint once")
            seen.add(n)
        if self.joint_names is None:
            if not names:
                raise _MsgError("name", "is empty", "the names of all actuated joints")
            # No model order given: the first good /joint_states message defines it.
            self.joint_names = list(names)
            self.joint_index = {n: i for i, n in enumerate(names)}
            self.order_from = (topic, index)
        unknown = [n for n in names if n not in self.joint_index]
        mismatch = unknown or len(seen) != len(self.joint_names)
        if mismatch and first and self.order_from is not None and self.order_from[0] != topic:
            self.mismatch(names, topic, index)
        if unknown:
            raise _MsgError(
                "name",
                f"unknown joint(s) {unknown}",
                f"only the model's joints {self.joint_names}",
            )
        missing = [n for n in self.joint_names if n not in seen]
        if missing:
            raise _MsgError("name", f"does not name joint(s) {missing}", "every actuated joint named")
        pos = {n: i for i, n in enumerate(names)}
        self.perms.append([pos[n] for n in self.joint_names])
        self.perm_names.append(tuple(names))
        pid = len(self.perms) - 1
        self.perm_ids[key] = pid
        return pid

    def mismatch(self, names: Any, topic: str, index: int):
        """The joint order came from another topic's message, and this one names other joints.

        Without the model's joint names either topic may be the wrong one, so the error is
        placed at the message that set the order and names both.
        """
        src_topic, src_index = self.order_from
        raise RecordingError(
            f"names joints {self.joint_names}, which set the joint order, but {topic} message {index} "
            f"names {list(names)}",
            path=self.path, topic=src_topic, index=src_index, field="name",
            expected="every topic naming the same joints (pass joint_names=, the model's joints, to "
            "have each message checked against them)",
        )

    # -- topics --------------------------------------------------------------------------

    def read_joint_topic(
        self, topic: str, entries: list[tuple[int, bytes, int]]
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Messages of /joint_states or /joint_commands -> (time (T,) s, {field: (T, J)})."""
        fields = _JOINT_FIELDS[topic]
        times: list[int] = []
        indices: list[int] = []
        pids: list[int] = []
        cols: dict[str, list] = {f: [] for f in fields}
        appends = [cols[f].append for f in fields]
        check_types = False
        last = None
        for i, (log_time, data, cid) in enumerate(entries):
            codec = self.codecs[cid]
            try:
                msg = codec.decode(data)
                t = _increasing_stamp_ns(msg, log_time, last)
                try:
                    names = msg["name"]
                    values = [msg[f] for f in fields]
                    n = len(names)
                    ok = type(names) in _SEQ_TYPES
                    for v in values:
                        if type(v) not in _SEQ_TYPES or len(v) != n:
                            ok = False
                except (KeyError, TypeError):
                    ok = False
                if not ok:
                    _explain_joint_msg(msg, fields)
                pid = self.perm_id(names, topic, i, not times)
            except _MsgError as e:
                if self.bad(topic, i, e):
                    break
                continue
            last = t
            check_types = check_types or codec.check_types
            times.append(t)
            indices.append(i)
            pids.append(pid)
            for append, v in zip(appends, values):
                append(v)

        J = len(self.joint_names) if self.joint_names is not None else 0
        arrays: dict[str, np.ndarray] = {}
        bad_rows: dict[int, RecordingError] = {}
        for f in fields:
            arr, bad = _to_array(cols[f], J, check_types)
            arrays[f] = arr
            for r, (c, problem) in bad.items():
                if r not in bad_rows:  # report the first bad field in message order
                    joint = self.perm_names[pids[r]][c]
                    bad_rows[r] = self.error(
                        topic, indices[r], f, f"entry {c} (joint '{joint}') {problem}", _FINITE
                    )
        keep = self.finish_values(topic, indices, bad_rows)

        if pids and any(self.perms[p] != list(range(J)) for p in set(pids)):
            # Messages listed joints in another order: gather columns into the model order.
            idx = np.asarray(self.perms, dtype=np.intp)[np.asarray(pids, dtype=np.intp)]
            for f in fields:
                arrays[f] = np.take_along_axis(arrays[f], idx, axis=1)
        time = _ns_to_seconds(times)
        self.kept[topic] = np.asarray(indices, dtype=np.int64)
        if keep is not None:
            time = time[keep]
            arrays = {f: a[keep] for f, a in arrays.items()}
            self.kept[topic] = self.kept[topic][keep]
        return time, arrays

    def read_vector_topic(
        self, topic: str, entries: list[tuple[int, bytes, int]]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Messages of /imu or /base_pose -> (time (T,) s, values (T, C) in _VECTOR_PATHS order)."""
        times: list[int] = []
        indices: list[int] = []
        rows: list[list] = []
        families: list[str] = []
        check_types = False
        last = None
        for i, (log_time, data, cid) in enumerate(entries):
            codec = self.codecs[cid]
            extract = _EXTRACTORS[(topic, codec.family)]
            try:
                msg = codec.decode(data)
                t = _increasing_stamp_ns(msg, log_time, last)
                row = extract(msg)
            except _MsgError as e:
                if self.bad(topic, i, e):
                    break
                continue
            last = t
            check_types = check_types or codec.check_types
            times.append(t)
            indices.append(i)
            rows.append(row)
            families.append(codec.family)

        ncols = len(_VECTOR_PATHS[(topic, "json")])
        arr, bad = _to_array(rows, ncols, check_types)
        bad_rows = {
            r: self.error(
                topic,
                indices[r],
                ".".join(_VECTOR_PATHS[(topic, families[r])][c]),
                problem,
                _FINITE,
            )
            for r, (c, problem) in bad.items()
        }
        keep = self.finish_values(topic, indices, bad_rows)
        time = _ns_to_seconds(times)
        self.kept[topic] = np.asarray(indices, dtype=np.int64)
        if keep is not None:
            time, arr = time[keep], arr[keep]
            self.kept[topic] = self.kept[topic][keep]
        return time, arr


def read_recording(
    path: str | os.PathLike,
    joint_names: Sequence[str] | None = None,
    skip_bad: bool = False,
    recover: bool = False,
) -> Recording:
    """Read a recording and check it against the format.

    Args:
        path: the MCAP file.
        joint_names: (J,) the model's joint order; every per-joint array is returned in this
            order, whatever order the messages list the joints in. Every message must name
            exactly these joints. If None, the order of the first /joint_states message is used.
        skip_bad: drop malformed messages (NaN, missing field, unknown joint, non-increasing
            time, ...) instead of raising; their count is in ``Recording.skipped_messages`` and
            is reported with ``warnings.warn``. Problems of the file as a whole (metadata,
            missing topics, encodings) always raise.
        recover: read a file that was cut off (its writer was killed, or the disk filled up):
            keep every complete chunk before the cut and report with ``warnings.warn`` what
            was lost (the log-time range of a chunk cut in the middle, and that anything
            after the last complete chunk is gone). Without it such a file raises a
            RecordingError that says how much ``recover=True`` would keep. A file whose
            CRCs or record lengths are wrong is corrupt, not cut off, and always raises.

    Returns:
        The Recording. Times are float64 seconds on the recording's clock: ``header.stamp``
        where a message has a header, else its MCAP ``log_time``.

    Raises:
        RecordingError: the file is missing, not MCAP, or breaks the format.
    """
    p = str(path)
    if joint_names is not None:
        joint_names = list(joint_names)
        if not joint_names or len(set(joint_names)) != len(joint_names):
            raise ValueError(f"joint_names must be non-empty and unique, got {joint_names}")
    scan = _scan_file(p)
    if scan.cut_off is not None and recover:
        # Said first, so that it also explains an error a recovered remnant may then raise.
        warnings.warn(f"{p}: {_cut_off_text(scan)}; reading what precedes the cut", stacklevel=2)
    if scan.cut_off is not None and not recover:
        raise RecordingError(_cut_off_text(scan), path=p,
                             expected="a complete MCAP file (read_recording(..., recover=True) reads "
                             "the messages before the cut)")
    meta = _parse_metadata(p, scan.metadata)
    reader = _Reader(p, joint_names, skip_bad)
    for cid, channel in scan.channels.items():
        if channel.topic in TOPIC_TYPES:
            schema = scan.schemas.get(channel.schema_id) if channel.schema_id else None
            reader.codecs[cid] = _make_codec(p, channel.topic, schema, channel)
    entries = scan.messages
    _check_required_topics(p, entries, scan.topics, "" if scan.cut_off is None else " before the cut")

    # /joint_states first: without joint_names, its first good message defines the order.
    js_time, js = reader.read_joint_topic("/joint_states", entries["/joint_states"])
    jc_time, jc = reader.read_joint_topic("/joint_commands", entries["/joint_commands"])
    imu, base_pose = _read_optional_topics(reader, entries)

    # Report what was skipped even if it leaves a required topic empty.
    skipped = sum(reader.skipped.values())
    if skipped:
        counts = ", ".join(f"{t}: {n}" for t, n in sorted(reader.skipped.items()))
        warnings.warn(
            f"{p}: skipped {skipped} bad message(s) ({counts}); e.g. {reader.first_skipped}",
            stacklevel=2,
        )
    for topic, t in (("/joint_states", js_time), ("/joint_commands", jc_time)):
        if len(t) == 0:
            raise RecordingError(
                f"all {len(entries[topic])} messages were bad and skipped",
                path=p,
                topic=topic,
                expected="at least one good message",
            )
    times = {"/joint_states": js_time, "/joint_commands": jc_time}
    for topic, samples in (("/imu", imu), ("/base_pose", base_pose)):
        if samples is not None:
            times[topic] = samples.time
    _check_clock(p, times, reader.kept)
    return Recording(
        robot=meta["robot"],
        setup=meta["setup"],
        control=meta["control"],
        joint_names=list(reader.joint_names),
        joint_states=JointStates(js_time, js["position"], js["velocity"], js["effort"]),
        joint_commands=JointCommands(
            jc_time, jc["position"], jc["velocity"], jc["effort"], jc["kp"], jc["kd"]
        ),
        imu=imu,
        base_pose=base_pose,
        base_pos=meta["base_pos"],
        base_quat=meta["base_quat"],
        description=meta["description"],
        path=p,
        skipped_messages=skipped,
    )


def _scan_file(p: str) -> _McapScan:
    """Scan the file at p, keeping the messages of the format's topics."""
    if not os.path.exists(p):
        raise RecordingError("no such file", path=p)
    if not os.path.isfile(p):
        raise RecordingError("is not a regular file", path=p)
    scan = _McapScan(p, TOPIC_TYPES)
    try:
        scan.run()
    except OSError as e:
        raise RecordingError(f"cannot be read ({e.strerror or e})", path=p) from None
    return scan


def _check_required_topics(p: str, entries: dict[str, list], all_topics: set[str], where: str = "") -> None:
    """Raise unless both required topics have messages; ``where`` qualifies "in file"."""
    for topic in _REQUIRED_TOPICS:
        if not entries[topic]:
            present = "present but has no messages" if topic in all_topics else "missing"
            raise RecordingError(
                f"required topic is {present}{where} (topics in file{where}: {sorted(all_topics)})",
                path=p,
                topic=topic,
            )


def _read_optional_topics(
    reader: _Reader, entries: dict[str, list]
) -> tuple[ImuSamples | None, BasePoses | None]:
    """/imu and /base_pose, each None when absent or when every message was skipped."""
    imu = base_pose = None
    if entries["/imu"]:
        t, v = reader.read_vector_topic("/imu", entries["/imu"])
        if len(t):
            imu = ImuSamples(t, v[:, 0:4].copy(), v[:, 4:7].copy(), v[:, 7:10].copy())
    if entries["/base_pose"]:
        t, v = reader.read_vector_topic("/base_pose", entries["/base_pose"])
        if len(t):
            base_pose = BasePoses(t, v[:, 0:3].copy(), v[:, 3:7].copy())
    return imu, base_pose


#: Longest plausible pause between two messages of a topic, or between the time ranges of two
#: topics (which share one clock), s. A longer one is a broken stamp: a tool that samples the
#: recording on a time grid would otherwise allocate for the whole gap.
MAX_GAP_S = 3600.0


def _check_clock(p: str, times: dict[str, np.ndarray], kept: dict[str, np.ndarray]) -> None:
    """Raise for a gap longer than MAX_GAP_S within a topic or between the topics' time ranges.

    ``times[topic]``: (T,) s, increasing; ``kept[topic]``: (T,) their message indices in the file.
    """
    spans = []
    for topic, t in times.items():
        gaps = np.diff(t)
        if len(gaps) and gaps.max() > MAX_GAP_S:
            i = int(np.argmax(gaps)) + 1
            raise RecordingError(
                f"time {t[i]:.6f} s is {gaps[i - 1]:.6g} s after the previous message's {t[i - 1]:.6f} s",
                path=p, topic=topic, index=int(kept[topic][i]), field="header.stamp",
                expected=f"a plausible stamp: at most {MAX_GAP_S:g} s after the previous message",
            )
        spans.append((float(t[0]), float(t[-1]), topic))
    spans.sort()
    end, end_topic = spans[0][1], spans[0][2]
    for t0, t1, topic in spans[1:]:
        if t0 - end > MAX_GAP_S:
            raise RecordingError(
                f"its first time {t0:.6f} s is {t0 - end:.6g} s after the last of {end_topic} ({end:.6f} s)",
                path=p, topic=topic, index=int(kept[topic][0]), field="header.stamp",
                expected=f"all topics on one clock: time ranges at most {MAX_GAP_S:g} s apart",
            )
        if t1 > end:
            end, end_topic = t1, topic


def _cut_off_text(scan: _McapScan) -> str:
    """What a cut-off file lost and what it still holds, for the error or the warning."""
    cut = scan.cut_off
    kept = {t: m for t, m in scan.messages.items() if m}
    counts = ", ".join(f"{t}: {len(m)}" for t, m in sorted(kept.items())) or "none"
    if cut.at is None:
        return (f"the file is cut off at byte {cut.size}, after its data section (the summary and footer "
                f"are missing); no messages were lost ({counts})")
    last = max((m[-1][0] for m in kept.values()), default=None)
    text = (f"the file is cut off at byte {cut.size}, inside the record at byte {cut.at} "
            "(no footer: the writer did not finish); ")
    if last is None:
        text += "no complete chunk of messages precedes the cut"
    else:
        text += (f"the complete chunks before the cut hold messages ({counts}) up to log time "
                 f"{_fmt_ns(last)}; what was logged after that is not in the file")
    if cut.partial is not None:
        text += f" (the cut chunk held log times {_fmt_ns(cut.partial[0])} to {_fmt_ns(cut.partial[1])})"
    return text
