"""Writing recordings: the streaming :class:`RecordingWriter` and :func:`write_recording`.

Both write with the ``mcap`` library (zstd chunks). JSON messages are compact ``json.dumps``;
ROS 2 messages are serialized by :class:`~.cdr._CdrOut`, byte-identical to ``mcap_ros2``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from legged_lab.io.recording.cdr import _CdrOut
from legged_lab.io.recording.data import Recording
from legged_lab.io.recording.metadata import _metadata_record
from legged_lab.io.recording.schema import JSON_SCHEMAS, ROS2_SCHEMAS
from legged_lab.io.recording.spec import (
    _JOINT_FIELDS,
    _NS_PER_S,
    _REQUIRED_TOPICS,
    CONTROLS,
    FORMAT_VERSION,
    METADATA_NAME,
    SETUPS,
    TOPIC_TYPES,
)


class RecordingWriter:
    """Streaming recording writer, used by ``play``; a context manager.

    Each call writes one message with ``header.stamp`` = ``log_time`` = ``t``. Times are
    seconds on the recording's clock, must be >= 0 (MCAP log times are unsigned ns) and must
    strictly increase per topic. Per-joint arrays are (J,) in ``joint_names`` order. Values
    must be finite: the format forbids NaN, so the writer refuses them rather than producing
    a file nobody can read.

    Args:
        path: the MCAP file to create (overwritten if it exists).
        robot: asset name.
        setup: "fixed_base" or "floating_base".
        joint_names: (J,) joint names.
        encoding: "json" (default) or "ros2".
        base_pos: (3,) m, required for fixed_base.
        base_quat: (4,) w x y z, required for fixed_base.
        description: free text.
        control: "joint_pd".
        flush_every_s: write the chunk in progress to the file (and flush it to the OS) once it
            spans this many seconds of recording time, so that a writer killed before
            :meth:`close` leaves a file whose complete chunks ``read_recording(...,
            recover=True)`` reads back. None: chunks of the mcap library's size only (1 MiB).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        robot: str,
        setup: str,
        joint_names: Sequence[str],
        encoding: str = "json",
        base_pos: Sequence[float] | np.ndarray | None = None,
        base_quat: Sequence[float] | np.ndarray | None = None,
        description: str = "",
        control: str = "joint_pd",
        flush_every_s: float | None = 1.0,
    ):
        from mcap.writer import CompressionType
        from mcap.writer import Writer as McapWriter

        if encoding not in ("json", "ros2"):
            raise ValueError(f"encoding must be 'json' or 'ros2', got {encoding!r}")
        if setup not in SETUPS:
            raise ValueError(f"setup must be one of {SETUPS}, got {setup!r}")
        if control not in CONTROLS:
            raise ValueError(f"control must be one of {CONTROLS}, got {control!r}")
        if not isinstance(robot, str) or not robot.strip():
            raise ValueError(f"robot must be a non-empty asset name, got {robot!r}")
        self.joint_names = [str(n) for n in joint_names]
        if not self.joint_names or len(set(self.joint_names)) != len(self.joint_names):
            raise ValueError(f"joint_names must be non-empty and unique, got {self.joint_names}")
        md = _metadata_record(robot, setup, control, base_pos, base_quat, description)

        self.path = str(path)
        self.encoding = encoding
        self._J = len(self.joint_names)
        self._last: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._closed = False
        self._flush_ns = None if flush_every_s is None else int(round(float(flush_every_s) * _NS_PER_S))
        self._chunk_start_ns: int | None = None
        self._file = open(self.path, "wb")
        try:
            self._mcap = McapWriter(self._file, compression=CompressionType.ZSTD, enable_data_crcs=True)
            self._mcap.start(
                profile="ros2" if encoding == "ros2" else "",
                library=f"legged_lab recording v{FORMAT_VERSION}",
            )
            self._mcap.add_metadata(METADATA_NAME, md)
            for topic in _REQUIRED_TOPICS:
                self._channel(topic)
        except BaseException:
            self._file.close()
            raise
        if encoding == "ros2":
            # Everything between the stamp and the first float array is the same in every
            # joint message (frame_id and the name list), so serialize it once.
            out = _CdrOut()
            out.stamp(0)
            out.string("")
            out.string_seq(self.joint_names)
            self._cdr_joint_block = bytes(out.b[12:])

    # -- internals -----------------------------------------------------------------------

    def _channel(self, topic: str) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            if self.encoding == "ros2":
                name = TOPIC_TYPES[topic]
                sid = self._mcap.register_schema(name, "ros2msg", ROS2_SCHEMAS[name].encode())
                cid = self._mcap.register_channel(topic, "cdr", sid)
            else:
                schema = JSON_SCHEMAS[topic]
                sid = self._mcap.register_schema(schema["title"], "jsonschema", json.dumps(schema).encode())
                cid = self._mcap.register_channel(topic, "json", sid)
            self._channels[topic] = cid
        return cid

    def _time_ns(self, topic: str, t: float) -> int:
        if self._closed:
            raise ValueError(f"RecordingWriter for {self.path} is closed")
        t = float(t)
        if not math.isfinite(t) or t < 0:
            raise ValueError(f"{topic}: time must be finite and >= 0 s, got {t!r}")
        ns = int(round(t * _NS_PER_S))
        last = self._last.get(topic)
        if last is not None and ns <= last:
            raise ValueError(
                f"{topic}: time {t!r} s is not after the previous message's "
                f"{last / _NS_PER_S!r} s (times must strictly increase per topic)"
            )
        if ns // _NS_PER_S > 2**31 - 1:
            raise ValueError(f"{topic}: time {t!r} s does not fit header.stamp.sec (int32)")
        return ns

    def _vec(self, topic: str, field: str, value: Any, n: int) -> np.ndarray:
        v = np.asarray(value, dtype=np.float64)
        if v.shape != (n,):
            raise ValueError(f"{topic}: {field} has shape {v.shape}, expected ({n},)")
        if not np.isfinite(v).all():
            raise ValueError(f"{topic}: {field} has NaN or inf: {v.tolist()}")
        return v

    def _write(self, topic: str, ns: int, data: bytes) -> None:
        self._mcap.add_message(self._channel(topic), log_time=ns, data=data, publish_time=ns)
        self._last[topic] = ns
        if self._flush_ns is not None:
            if self._chunk_start_ns is None:
                self._chunk_start_ns = ns
            elif ns - self._chunk_start_ns >= self._flush_ns:
                self._mcap.flush()
                self._chunk_start_ns = None

    def _write_joints(self, topic: str, t: float, arrays: dict[str, Any]) -> None:
        ns = self._time_ns(topic, t)
        vecs = [self._vec(topic, f, arrays[f], self._J) for f in _JOINT_FIELDS[topic]]
        if self.encoding == "ros2":
            out = _CdrOut()
            out.stamp(ns)
            out.b += self._cdr_joint_block
            for v in vecs:
                out.f64_seq(v)
            data = bytes(out.b)
        else:
            sec, nanosec = divmod(ns, _NS_PER_S)
            msg = {"header": {"stamp": {"sec": sec, "nanosec": nanosec}}, "name": self.joint_names}
            for f, v in zip(_JOINT_FIELDS[topic], vecs):
                msg[f] = v.tolist()
            data = json.dumps(msg, separators=(",", ":")).encode()
        self._write(topic, ns, data)

    # -- public --------------------------------------------------------------------------

    def joint_states(self, t: float, position: Any, velocity: Any, effort: Any) -> None:
        """Write one /joint_states message: (J,) rad, rad/s, N·m at time t (s)."""
        self._write_joints("/joint_states", t, {"position": position, "velocity": velocity, "effort": effort})

    def joint_commands(self, t: float, position: Any, velocity: Any, effort: Any, kp: Any, kd: Any) -> None:
        """Write one /joint_commands message: (J,) rad, rad/s, tau_ff N·m, N·m/rad, N·m·s/rad."""
        self._write_joints(
            "/joint_commands",
            t,
            {"position": position, "velocity": velocity, "effort": effort, "kp": kp, "kd": kd},
        )

    def imu(self, t: float, orientation_wxyz: Any, angular_velocity: Any, linear_acceleration: Any) -> None:
        """Write one /imu message: (4,) w x y z, (3,) rad/s, (3,) m/s², body frame."""
        topic = "/imu"
        ns = self._time_ns(topic, t)
        q = self._vec(topic, "orientation", orientation_wxyz, 4)
        w = self._vec(topic, "angular_velocity", angular_velocity, 3)
        a = self._vec(topic, "linear_acceleration", linear_acceleration, 3)
        if self.encoding == "ros2":
            out = _CdrOut()
            out.stamp(ns)
            out.string("imu")
            cov = np.zeros(9)  # all-zero covariance means "unknown" in sensor_msgs/Imu
            for v in (q[[1, 2, 3, 0]], cov, w, cov, a, cov):
                out.f64_fixed(v)
            data = bytes(out.b)
        else:
            sec, nanosec = divmod(ns, _NS_PER_S)
            msg = {
                "header": {"stamp": {"sec": sec, "nanosec": nanosec}},
                "orientation": dict(zip("xyzw", q[[1, 2, 3, 0]].tolist())),
                "angular_velocity": dict(zip("xyz", w.tolist())),
                "linear_acceleration": dict(zip("xyz", a.tolist())),
            }
            data = json.dumps(msg, separators=(",", ":")).encode()
        self._write(topic, ns, data)

    def base_pose(self, t: float, position: Any, orientation_wxyz: Any) -> None:
        """Write one /base_pose message: (3,) m, (4,) w x y z, world frame."""
        topic = "/base_pose"
        ns = self._time_ns(topic, t)
        p = self._vec(topic, "position", position, 3)
        q = self._vec(topic, "orientation", orientation_wxyz, 4)
        if self.encoding == "ros2":
            out = _CdrOut()
            out.stamp(ns)
            out.string("world")
            out.f64_fixed(np.concatenate([p, q[[1, 2, 3, 0]]]))
            data = bytes(out.b)
        else:
            sec, nanosec = divmod(ns, _NS_PER_S)
            msg = {
                "header": {"stamp": {"sec": sec, "nanosec": nanosec}},
                "position": dict(zip("xyz", p.tolist())),
                "orientation": dict(zip("xyzw", q[[1, 2, 3, 0]].tolist())),
            }
            data = json.dumps(msg, separators=(",", ":")).encode()
        self._write(topic, ns, data)

    def close(self) -> None:
        """Write the MCAP summary and close the file. Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            self._mcap.finish()
        finally:
            self._file.close()

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, *exc: Any) -> None:
        # Close even on error so what was recorded until then is a valid file.
        self.close()


def _check_shape(name: str, a: Any, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"{name} has shape {arr.shape}, expected {shape}")
    return arr


#: One topic of write_recording: (topic, (T,) times in s, emit(writer, t, i) writes sample i).
_Topic = tuple[str, np.ndarray, Callable[[RecordingWriter, float, int], None]]


def write_recording(path: str | os.PathLike, rec: Recording, encoding: str = "json") -> None:
    """Write a whole Recording to ``path`` (atomically: a temporary file, then os.replace).

    Messages of all topics are written merged in time order, as a live recorder would.

    Args:
        path: the MCAP file.
        rec: the recording; per-joint arrays (T, J) in ``rec.joint_names`` order.
        encoding: "json" (default) or "ros2".

    Raises:
        ValueError: shapes disagree, values are not finite, times do not strictly increase.
    """
    topics = _topic_emitters(rec)
    _check_increasing(topics)
    # Merge in time order; the stable sort keeps each topic's own order on ties.
    all_t = np.concatenate([tt for _, tt, _ in topics])
    which = np.concatenate([np.full(len(tt), k) for k, (_, tt, _) in enumerate(topics)])
    local = np.concatenate([np.arange(len(tt)) for _, tt, _ in topics])
    order = np.argsort(all_t, kind="stable")

    final = Path(path)
    tmp = final.with_name(f".{final.name}.tmp-{os.getpid()}")
    try:
        with RecordingWriter(
            tmp,
            robot=rec.robot,
            setup=rec.setup,
            joint_names=rec.joint_names,
            encoding=encoding,
            base_pos=rec.base_pos,
            base_quat=rec.base_quat,
            description=rec.description,
            control=rec.control,
            flush_every_s=None,  # the file appears whole or not at all: no need for small chunks
        ) as w:
            for k in order:
                topic, tt, emit = topics[which[k]]
                i = int(local[k])
                try:
                    emit(w, float(tt[i]), i)
                except ValueError as e:
                    raise ValueError(f"sample {i}: {e}") from None
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _topic_emitters(rec: Recording) -> list[_Topic]:
    """Check the shapes of every topic of rec and return its _Topic entries, required ones first."""
    J = len(rec.joint_names)
    topics: list[_Topic] = []

    js = rec.joint_states
    t = np.asarray(js.time, dtype=np.float64).reshape(-1)
    sp, sv, se = (
        _check_shape(f"joint_states.{f}", getattr(js, f), (len(t), J))
        for f in ("position", "velocity", "effort")
    )
    topics.append(("/joint_states", t, lambda w, ti, i: w.joint_states(ti, sp[i], sv[i], se[i])))

    jc = rec.joint_commands
    t = np.asarray(jc.time, dtype=np.float64).reshape(-1)
    cp, cv, ce, ck, cd = (
        _check_shape(f"joint_commands.{f}", getattr(jc, f), (len(t), J))
        for f in ("position", "velocity", "effort", "kp", "kd")
    )
    topics.append(
        (
            "/joint_commands",
            t,
            lambda w, ti, i: w.joint_commands(ti, cp[i], cv[i], ce[i], ck[i], cd[i]),
        )
    )
    if rec.imu is not None:
        t = np.asarray(rec.imu.time, dtype=np.float64).reshape(-1)
        iq = _check_shape("imu.orientation", rec.imu.orientation, (len(t), 4))
        iw = _check_shape("imu.angular_velocity", rec.imu.angular_velocity, (len(t), 3))
        ia = _check_shape("imu.linear_acceleration", rec.imu.linear_acceleration, (len(t), 3))
        topics.append(("/imu", t, lambda w, ti, i: w.imu(ti, iq[i], iw[i], ia[i])))
    if rec.base_pose is not None:
        t = np.asarray(rec.base_pose.time, dtype=np.float64).reshape(-1)
        bp = _check_shape("base_pose.position", rec.base_pose.position, (len(t), 3))
        bq = _check_shape("base_pose.orientation", rec.base_pose.orientation, (len(t), 4))
        topics.append(("/base_pose", t, lambda w, ti, i: w.base_pose(ti, bp[i], bq[i])))
    return topics


def _check_increasing(topics: list[_Topic]) -> None:
    for topic, tt, _ in topics:
        # Checked here, not only by the writer: the merge in write_recording would silently sort them.
        bad = np.flatnonzero(~(np.diff(tt) > 0))
        if len(bad):
            i = int(bad[0]) + 1
            raise ValueError(
                f"{topic}: sample {i}: time {tt[i]!r} s is not after the previous sample's "
                f"{tt[i - 1]!r} s (times must strictly increase per topic)"
            )
