"""Read and write legged_lab recordings: MCAP files, format version 1.

The format is specified in ``shared/specs/recording.md``; this module follows it exactly and
rejects anything else with a :class:`RecordingError` that names the file, the topic, the
message index and the field, and says what was expected.

A recording holds, on one clock:

* ``/joint_states`` (required): measured joint position (rad), velocity (rad/s), effort (N·m).
* ``/joint_commands`` (required): commanded position, velocity, feedforward torque ``tau_ff``,
  ``kp`` (N·m/rad) and ``kd`` (N·m·s/rad), as sent to the drivers.
* ``/imu`` (optional): body-frame orientation, angular velocity (rad/s), linear acceleration
  (m/s²).
* ``/base_pose`` (optional): world-frame base position (m) and orientation.

plus one metadata record ``legged_lab.recording`` (robot, setup, control, ...).

Two encodings are read and written: JSON (profile ``""``, ``jsonschema`` schemas, ``json``
messages) and ROS 2 (profile ``ros2``, ``ros2msg`` schemas embedded in the file, ``cdr``
messages). The reader picks the decoder per channel, so one file may even mix them.

Quaternions are **w x y z** in memory everywhere in this module; the files store them as
``{x, y, z, w}`` objects / ``geometry_msgs/Quaternion``, as the spec says.

Speed: a 60 s recording at 500 Hz holds 30 000 messages per topic. The reader scans the MCAP
records itself (the ``mcap`` library's reader costs more per message than all our checks
together), decodes each message into plain Python lists, checks structure per message, and
converts each field to NumPy in one ``np.array`` call, checking values (types, NaN, inf)
vectorised. For the standard ROS 2 message definitions it uses a hand-written CDR codec
(``struct`` on whole arrays), byte-identical to ``mcap_ros2``'s, because the generic
``mcap_ros2`` decoder reads one float at a time; any other definition embedded in a file is
decoded with the generic ``mcap_ros2`` decoder. Writing uses the ``mcap`` library.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import re
import struct
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

__all__ = [
    "RecordingError",
    "JointStates",
    "JointCommands",
    "ImuSamples",
    "BasePoses",
    "Recording",
    "read_recording",
    "write_recording",
    "RecordingWriter",
    "FORMAT_VERSION",
    "METADATA_NAME",
    "SETUPS",
    "CONTROLS",
    "TOPIC_TYPES",
]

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
_NUM_TYPES = frozenset((float, int))  # bool is deliberately not a number here
_MISSING = object()  # field absent
_NOT_OBJECT = object()  # parent of the field is not an object


# --------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------


class RecordingError(ValueError):
    """A recording file does not follow the format.

    The message reads ``<file>: topic <t>, message <i>, field '<f>': <problem>; expected <x>``
    (parts that do not apply are left out). ``message <i>`` is the 0-based index of the message
    among the messages of that topic, in file order. The parts are also attributes.
    """

    def __init__(
        self,
        problem: str,
        *,
        path: str | os.PathLike | None = None,
        topic: str | None = None,
        index: int | None = None,
        field: str | None = None,
        expected: str | None = None,
        where: str | None = None,
    ):
        self.problem = problem
        self.path = None if path is None else str(path)
        self.topic = topic
        self.index = index
        self.field = field
        self.expected = expected
        loc = []
        if where is not None:
            loc.append(where)
        if topic is not None:
            loc.append(f"topic {topic}")
        if index is not None:
            loc.append(f"message {index}")
        if field is not None:
            loc.append(f"{'key' if where and where.startswith('metadata') else 'field'} '{field}'")
        text = f"{self.path}: " if self.path is not None else ""
        if loc:
            text += ", ".join(loc) + ": "
        text += problem
        if expected:
            text += f"; expected {expected}"
        super().__init__(text)


class _MsgError(Exception):
    """One message is bad; the topic loop adds file, topic and index and decides to skip."""

    def __init__(self, field: str, problem: str, expected: str | None = None):
        super().__init__(field, problem, expected)
        self.field = field
        self.problem = problem
        self.expected = expected


# --------------------------------------------------------------------------------------------
# Data classes
# --------------------------------------------------------------------------------------------


@dataclass
class JointStates:
    """``/joint_states``: what the robot measured. Columns follow ``Recording.joint_names``.

    Attributes:
        time: (T,) float64, s.
        position: (T, J) rad.
        velocity: (T, J) rad/s.
        effort: (T, J) N·m.
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


@dataclass
class JointCommands:
    """``/joint_commands``: what was sent to the drivers, at the time it was sent.

    Each driver applies ``tau = kp*(position - q) + kd*(velocity - qd) + effort``, clipped to
    the motor limit, and holds the command until the next one.

    Attributes:
        time: (T,) float64, s.
        position: (T, J) rad.
        velocity: (T, J) rad/s.
        effort: (T, J) feedforward torque ``tau_ff``, N·m.
        kp: (T, J) N·m/rad.
        kd: (T, J) N·m·s/rad.
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    kp: np.ndarray
    kd: np.ndarray


@dataclass
class ImuSamples:
    """``/imu``: body-frame IMU.

    Attributes:
        time: (T,) float64, s.
        orientation: (T, 4) quaternion, **w x y z**.
        angular_velocity: (T, 3) rad/s.
        linear_acceleration: (T, 3) m/s².
    """

    time: np.ndarray
    orientation: np.ndarray
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray


@dataclass
class BasePoses:
    """``/base_pose``: world-frame base pose, e.g. from motion capture.

    Attributes:
        time: (T,) float64, s.
        position: (T, 3) m.
        orientation: (T, 4) quaternion, **w x y z**.
    """

    time: np.ndarray
    position: np.ndarray
    orientation: np.ndarray


@dataclass
class Recording:
    """A whole recording in memory.

    Attributes:
        robot: asset name, e.g. ``"go1"``.
        setup: ``"fixed_base"`` or ``"floating_base"``.
        control: ``"joint_pd"``.
        joint_names: (J,) the column order of every per-joint array.
        joint_states, joint_commands: the required topics.
        imu, base_pose: the optional topics, ``None`` when absent.
        base_pos: (3,) m, world position of the welded base (``fixed_base``).
        base_quat: (4,) w x y z, world orientation of the welded base (``fixed_base``).
        description: free text.
        path: the file it was read from, if any.
        skipped_messages: how many bad messages ``read_recording(skip_bad=True)`` dropped.
    """

    robot: str
    setup: str
    control: str
    joint_names: list[str]
    joint_states: JointStates
    joint_commands: JointCommands
    imu: ImuSamples | None = None
    base_pose: BasePoses | None = None
    base_pos: np.ndarray | None = None
    base_quat: np.ndarray | None = None
    description: str = ""
    path: str | None = None
    skipped_messages: int = 0


# --------------------------------------------------------------------------------------------
# Schemas embedded by the writers
# --------------------------------------------------------------------------------------------

_SEP = "=" * 80
_ROS2_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_ROS2_TIME = "int32 sec\nuint32 nanosec\n"
_ROS2_QUATERNION = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
_ROS2_XYZ = "float64 x\nfloat64 y\nfloat64 z\n"


def _ros2msg(top: str, deps: Sequence[tuple[str, str]]) -> str:
    """Concatenate a ros2msg definition with its dependencies, the way rosbag2 embeds them."""
    parts = [top]
    for name, text in deps:
        parts.append(f"{_SEP}\nMSG: {name}\n{text}")
    return "\n".join(parts)


_HEADER_DEPS = [("std_msgs/Header", _ROS2_HEADER), ("builtin_interfaces/Time", _ROS2_TIME)]
ROS2_SCHEMAS = {
    "sensor_msgs/msg/JointState": _ros2msg(
        "std_msgs/Header header\n\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
        _HEADER_DEPS,
    ),
    "legged_lab_msgs/msg/JointCommand": _ros2msg(
        "# Joint PD command as sent to the drivers:\n"
        "# tau = kp*(position - q) + kd*(velocity - qd) + effort, clipped to the motor limit.\n"
        "std_msgs/Header header\n\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
        "float64[] effort\nfloat64[] kp\nfloat64[] kd\n",
        _HEADER_DEPS,
    ),
    "sensor_msgs/msg/Imu": _ros2msg(
        "std_msgs/Header header\n\ngeometry_msgs/Quaternion orientation\n"
        "float64[9] orientation_covariance\n\ngeometry_msgs/Vector3 angular_velocity\n"
        "float64[9] angular_velocity_covariance\n\ngeometry_msgs/Vector3 linear_acceleration\n"
        "float64[9] linear_acceleration_covariance\n",
        _HEADER_DEPS + [("geometry_msgs/Quaternion", _ROS2_QUATERNION), ("geometry_msgs/Vector3", _ROS2_XYZ)],
    ),
    "geometry_msgs/msg/PoseStamped": _ros2msg(
        "std_msgs/Header header\nPose pose\n",
        _HEADER_DEPS
        + [
            ("geometry_msgs/Pose", "Point position\nQuaternion orientation\n"),
            ("geometry_msgs/Point", _ROS2_XYZ),
            ("geometry_msgs/Quaternion", _ROS2_QUATERNION),
        ],
    ),
}

_JS_HEADER = {
    "type": "object",
    "properties": {
        "stamp": {
            "type": "object",
            "properties": {
                "sec": {"type": "integer"},
                "nanosec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
            },
            "required": ["sec", "nanosec"],
        }
    },
    "required": ["stamp"],
}
_JS_NUMBERS = {"type": "array", "items": {"type": "number"}}


def _js_xyz(keys: str) -> dict:
    return {
        "type": "object",
        "properties": {k: {"type": "number"} for k in keys},
        "required": list(keys),
    }


def _js_object(title: str, props: dict) -> dict:
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "type": "object",
        "properties": {"header": _JS_HEADER, **props},
        "required": [k for k in props],
    }


JSON_SCHEMAS = {
    "/joint_states": _js_object(
        "legged_lab/JointState",
        {
            "name": {"type": "array", "items": {"type": "string"}},
            **{f: _JS_NUMBERS for f in _JOINT_FIELDS["/joint_states"]},
        },
    ),
    "/joint_commands": _js_object(
        "legged_lab/JointCommand",
        {
            "name": {"type": "array", "items": {"type": "string"}},
            **{f: _JS_NUMBERS for f in _JOINT_FIELDS["/joint_commands"]},
        },
    ),
    "/imu": _js_object(
        "legged_lab/Imu",
        {
            "orientation": _js_xyz("xyzw"),
            "angular_velocity": _js_xyz("xyz"),
            "linear_acceleration": _js_xyz("xyz"),
        },
    ),
    "/base_pose": _js_object(
        "legged_lab/PoseStamped",
        {"position": _js_xyz("xyz"), "orientation": _js_xyz("xyzw")},
    ),
}


# --------------------------------------------------------------------------------------------
# ros2msg parsing: enough to recognise the standard layouts and pick the fast codec
# --------------------------------------------------------------------------------------------

_PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string wstring".split()
)
_BUILTIN_TIME = [("int32", "sec"), ("uint32", "nanosec")]


def _short_type(name: str) -> str:
    """``pkg/msg/Type`` and ``pkg/Type`` both become ``pkg/Type``."""
    parts = name.split("/")
    return f"{parts[0]}/{parts[-1]}" if len(parts) >= 2 else name


def _ros2_layout(schema_name: str, text: str) -> tuple[tuple[str, str], ...]:
    """Flatten a concatenated ros2msg definition into ``((dotted.field, type), ...)``.

    Two definitions with equal layouts serialize identically in CDR, so equality with the
    layout of our own schema proves our fast codec reads the file correctly. Constants and
    comments do not affect the wire format and are dropped; default values likewise.
    """
    blocks: dict[str, list[tuple[str, str]]] = {}
    name = _short_type(schema_name)
    for block in re.split(r"^={3,}\s*$", text, flags=re.MULTILINE):
        fields: list[tuple[str, str]] = []
        for raw in block.splitlines():
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            if line.startswith("MSG:"):
                name = _short_type(line[4:].strip())
                continue
            tokens = line.split()
            if len(tokens) < 2:
                raise ValueError(f"cannot parse line {raw!r}")
            if "=" in tokens[1] or (len(tokens) > 2 and tokens[2].startswith("=")):
                continue  # a constant: not serialized
            fields.append((tokens[0], tokens[1]))
        blocks[name] = fields
    blocks.setdefault("builtin_interfaces/Time", _BUILTIN_TIME)
    blocks.setdefault("builtin_interfaces/Duration", _BUILTIN_TIME)

    out: list[tuple[str, str]] = []

    def flatten(type_name: str, prefix: str, depth: int) -> None:
        if depth > 16:
            raise ValueError("message definitions nest too deep")
        pkg = type_name.split("/")[0]
        for ftype, fname in blocks[type_name]:
            base, bracket, suffix = ftype.partition("[")
            if base in _PRIMITIVES or base.startswith("string<="):
                out.append((prefix + fname, ftype))
                continue
            if "/" in base:
                resolved = _short_type(base)
            elif base == "Header":
                resolved = "std_msgs/Header"
            else:
                resolved = f"{pkg}/{base}"
            if bracket:  # arrays of messages: not a layout we fast-path, keep it opaque
                out.append((prefix + fname, f"{resolved}[{suffix}"))
            else:
                flatten(resolved, f"{prefix}{fname}.", depth + 1)

    flatten(_short_type(schema_name), "", 0)
    return tuple(out)


_CANONICAL_LAYOUTS = {t: _ros2_layout(t, ROS2_SCHEMAS[t]) for t in ROS2_SCHEMAS}


# --------------------------------------------------------------------------------------------
# Fast CDR codec for the standard layouts (little-endian plain CDR, as ROS 2 writes it)
# --------------------------------------------------------------------------------------------
# CDR aligns each primitive to its size, counted from the end of the 4-byte encapsulation
# header; strings and sequences are a uint32 length followed by the data (strings include a
# terminating NUL). These helpers return the value and the new offset.

_CDR_LE = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_F64_STRUCTS: dict[int, struct.Struct] = {}


def _f64_struct(n: int) -> struct.Struct:
    s = _F64_STRUCTS.get(n)
    if s is None:
        s = _F64_STRUCTS[n] = struct.Struct(f"<{n}d")
    return s


def _cdr_string(data: bytes, off: int) -> tuple[str, int]:
    off += -(off - 4) % 4
    (n,) = _U32.unpack_from(data, off)
    off += 4
    if n > len(data) - off:
        raise ValueError("string runs past the end of the message")
    # Serializers differ on whether an empty string has length 0 or 1 (just the NUL).
    return (data[off : off + n - 1].decode("utf-8") if n > 1 else ""), off + n


def _cdr_string_seq(data: bytes, off: int) -> tuple[tuple[str, ...], int]:
    off += -(off - 4) % 4
    (n,) = _U32.unpack_from(data, off)
    off += 4
    if n > len(data) - off:
        raise ValueError("sequence runs past the end of the message")
    out = []
    for _ in range(n):
        s, off = _cdr_string(data, off)
        out.append(s)
    return tuple(out), off


def _cdr_f64_seq(data: bytes, off: int) -> tuple[tuple[float, ...], int]:
    off += -(off - 4) % 4
    (n,) = _U32.unpack_from(data, off)
    off += 4
    if n == 0:
        return (), off  # mcap_ros2 and Fast-CDR add no 8-byte padding before an empty sequence
    off += -(off - 4) % 8
    if 8 * n > len(data) - off:
        raise ValueError("sequence runs past the end of the message")
    return _f64_struct(n).unpack_from(data, off), off + 8 * n


def _cdr_header(data: bytes) -> tuple[dict, int]:
    sec, nanosec = _STAMP.unpack_from(data, 4)
    _frame_id, off = _cdr_string(data, 12)
    return {"stamp": {"sec": sec, "nanosec": nanosec}}, off


class _FastJointDecoder:
    """CDR decoder for ``sensor_msgs/JointState`` and ``legged_lab_msgs/JointCommand``.

    The name sequence is the same in nearly every message, so its raw bytes are cached and
    compared in one slice instead of decoding J strings per message.
    """

    def __init__(self, fields: Sequence[str]):
        self.fields = tuple(fields)
        self._names: tuple[int, bytes, tuple[str, ...]] | None = None

    def __call__(self, data: bytes) -> dict:
        header, off = _cdr_header(data)
        cache = self._names
        if cache is not None and cache[0] == off and data.startswith(cache[1], off):
            names = cache[2]
            off += len(cache[1])
        else:
            start = off
            names, off = _cdr_string_seq(data, off)
            self._names = (start, bytes(data[start:off]), names)
        msg = {"header": header, "name": names}
        for f in self.fields:
            msg[f], off = _cdr_f64_seq(data, off)
        return msg


_IMU_BODY = struct.Struct("<37d")  # quaternion 4, cov 9, vector 3, cov 9, vector 3, cov 9
_POSE_BODY = struct.Struct("<7d")  # point 3, quaternion 4


def _fast_imu(data: bytes) -> dict:
    header, off = _cdr_header(data)
    off += -(off - 4) % 8
    v = _IMU_BODY.unpack_from(data, off)
    return {
        "header": header,
        "orientation": {"x": v[0], "y": v[1], "z": v[2], "w": v[3]},
        "angular_velocity": {"x": v[13], "y": v[14], "z": v[15]},
        "linear_acceleration": {"x": v[25], "y": v[26], "z": v[27]},
    }


def _fast_pose(data: bytes) -> dict:
    header, off = _cdr_header(data)
    off += -(off - 4) % 8
    v = _POSE_BODY.unpack_from(data, off)
    return {
        "header": header,
        "pose": {
            "position": {"x": v[0], "y": v[1], "z": v[2]},
            "orientation": {"x": v[3], "y": v[4], "z": v[5], "w": v[6]},
        },
    }


class _CdrOut:
    """Little-endian CDR serializer for the writer's fixed message layouts."""

    __slots__ = ("b",)

    def __init__(self) -> None:
        self.b = bytearray(_CDR_LE)

    def align(self, size: int) -> None:
        pad = -(len(self.b) - 4) % size
        if pad:
            self.b += bytes(pad)

    def stamp(self, ns: int) -> None:
        sec, nanosec = divmod(ns, _NS_PER_S)
        self.b += _STAMP.pack(sec, nanosec)

    def string(self, s: str) -> None:
        e = s.encode("utf-8")
        self.align(4)
        self.b += _U32.pack(len(e) + 1)
        self.b += e
        self.b += b"\x00"

    def string_seq(self, items: Sequence[str]) -> None:
        self.align(4)
        self.b += _U32.pack(len(items))
        for s in items:
            self.string(s)

    def f64_seq(self, a: np.ndarray) -> None:
        self.align(4)
        self.b += _U32.pack(len(a))
        if len(a):
            self.align(8)
            self.b += a.astype("<f8", copy=False).tobytes()

    def f64_fixed(self, a: np.ndarray) -> None:
        self.align(8)
        self.b += a.astype("<f8", copy=False).tobytes()


# --------------------------------------------------------------------------------------------
# MCAP scanning
# --------------------------------------------------------------------------------------------
# The mcap library's reader parses every record field by field in Python and costs ~15 µs per
# message, more than all our own checks together, so the reader scans the file itself: one
# linear pass over the data section (records are opcode u8, length u64, content), inflating
# each chunk once and slicing messages out of it with struct. Index and summary records are
# not needed for a full read and are skipped. Writing still uses the mcap library.

_MAGIC = b"\x89MCAP0\r\n"
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_METADATA, _OP_DATA_END = 0x0C, 0x0F
_OPLEN = struct.Struct("<BQ")
_MSG_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log_time, publish_time
_U16 = struct.Struct("<H")
_U16U16 = struct.Struct("<HH")
_U64 = struct.Struct("<Q")
_CHUNK_HEAD = struct.Struct("<QQQI")  # start time, end time, uncompressed size, crc


class _Corrupt(Exception):
    """The file breaks the MCAP record structure at some byte offset."""


@dataclass
class _Schema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass
class _Channel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str


@dataclass
class _Metadata:
    name: str
    metadata: dict[str, str]


def _mcap_str(buf: bytes, off: int, end: int) -> tuple[str, int]:
    if off + 4 > end:
        raise _Corrupt("string length past the end of its record")
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    if off + n > end:
        raise _Corrupt("string past the end of its record")
    return buf[off : off + n].decode("utf-8"), off + n


def _mcap_map(buf: bytes, off: int, end: int) -> tuple[dict[str, str], int]:
    if off + 4 > end:
        raise _Corrupt("map length past the end of its record")
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    stop = off + n
    if stop > end:
        raise _Corrupt("map past the end of its record")
    out = {}
    while off < stop:
        k, off = _mcap_str(buf, off, stop)
        v, off = _mcap_str(buf, off, stop)
        out[k] = v
    return out, stop


class _McapScan:
    """One linear pass over an MCAP file, keeping the messages of the topics we want.

    After :meth:`run`: ``metadata`` (all metadata records), ``channels`` and ``schemas`` by
    id, ``topics`` (every topic seen) and ``messages[topic]`` = [(log_time ns, data, channel
    id)] in file order.
    """

    def __init__(self, path: str, wanted: Iterable[str]):
        self.path = path
        self.wanted = set(wanted)
        self.metadata: list[_Metadata] = []
        self.schemas: dict[int, _Schema] = {}
        self.channels: dict[int, _Channel] = {}
        self.topics: set[str] = set()
        self.messages: dict[str, list[tuple[int, bytes, int]]] = {t: [] for t in self.wanted}
        self._keep: dict[int, list] = {}  # channel id -> message list of a wanted topic

    def run(self) -> None:
        with open(self.path, "rb") as f:
            if f.read(8) != _MAGIC:
                raise RecordingError("not an MCAP file (bad magic bytes)", path=self.path)
            pos = 8
            while True:
                head = f.read(9)
                if len(head) < 9:
                    raise RecordingError(
                        f"MCAP file is truncated: it ends at byte {pos + len(head)} without "
                        "a DataEnd or Footer record (was the writer closed?)",
                        path=self.path,
                    )
                op, n = _OPLEN.unpack(head)
                if op in (_OP_DATA_END, _OP_FOOTER):
                    return  # the summary section holds nothing a full read needs
                if op in (_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_METADATA):
                    body = f.read(n)
                    if len(body) < n:
                        raise RecordingError(
                            f"MCAP file is truncated inside the record at byte {pos}",
                            path=self.path,
                        )
                    try:
                        if op == _OP_CHUNK:
                            self._chunk(body)
                        elif op == _OP_METADATA:
                            name, off = _mcap_str(body, 0, n)
                            md, _ = _mcap_map(body, off, n)
                            self.metadata.append(_Metadata(name, md))
                        else:
                            self._records(body, 0, n, op_first=(op, 0, n))
                    except (_Corrupt, struct.error, UnicodeDecodeError) as e:
                        raise RecordingError(
                            f"corrupt MCAP record at byte {pos}: {e}", path=self.path
                        ) from None
                else:
                    f.seek(n, os.SEEK_CUR)  # header, indexes, attachments, unknown records
                pos += 9 + n

    def _chunk(self, body: bytes) -> None:
        n = len(body)
        if n < _CHUNK_HEAD.size:
            raise _Corrupt("chunk too short")
        _t0, _t1, size, _crc = _CHUNK_HEAD.unpack_from(body, 0)
        compression, off = _mcap_str(body, _CHUNK_HEAD.size, n)
        if off + 8 > n:
            raise _Corrupt("chunk records length past the end of the chunk")
        (m,) = _U64.unpack_from(body, off)
        off += 8
        if off + m > n:
            raise _Corrupt("chunk records past the end of the chunk")
        raw = body[off : off + m]
        if compression == "zstd":
            import zstandard

            try:
                data = zstandard.ZstdDecompressor().decompress(raw, max_output_size=size)
            except zstandard.ZstdError as e:
                raise _Corrupt(f"zstd chunk cannot be decompressed ({e})") from None
        elif compression == "lz4":
            import lz4.frame

            try:
                data = lz4.frame.decompress(raw)
            except RuntimeError as e:
                raise _Corrupt(f"lz4 chunk cannot be decompressed ({e})") from None
        elif compression == "":
            data = raw
        else:
            raise _Corrupt(f"unsupported chunk compression {compression!r}")
        if len(data) != size:
            raise _Corrupt(f"chunk inflates to {len(data)} bytes, its header says {size}")
        self._records(data, 0, len(data))

    def _records(self, buf: bytes, off: int, end: int, op_first: tuple | None = None) -> None:
        """Parse schema, channel and message records in buf[off:end] (a chunk, or one record)."""
        keep = self._keep
        unpack_oplen = _OPLEN.unpack_from
        unpack_msg = _MSG_HEAD.unpack_from
        while off < end:
            if op_first is not None:  # a top-level record whose body is buf[off:end]
                op, start, rend = op_first
                op_first = None
            else:
                if off + 9 > end:
                    raise _Corrupt("record header past the end of the chunk")
                op, n = unpack_oplen(buf, off)
                start = off + 9
                rend = start + n
                if rend > end:
                    raise _Corrupt("record past the end of the chunk")
            off = rend
            if op == _OP_MESSAGE:
                if rend - start < 22:
                    raise _Corrupt("message record too short")
                cid, _seq, log_time, _pub = unpack_msg(buf, start)
                lst = keep.get(cid)
                if lst is None:
                    if cid not in self.channels:
                        raise _Corrupt(f"message on channel {cid}, which was never defined")
                    continue
                lst.append((log_time, buf[start + 22 : rend], cid))
            elif op == _OP_CHANNEL:
                cid, sid = _U16U16.unpack_from(buf, start)
                topic, p = _mcap_str(buf, start + 4, rend)
                enc, p = _mcap_str(buf, p, rend)
                if sid != 0 and sid not in self.schemas:
                    raise _Corrupt(f"channel {cid} uses schema {sid}, which was never defined")
                self.channels[cid] = _Channel(cid, sid, topic, enc)
                self.topics.add(topic)
                if topic in self.wanted:
                    keep[cid] = self.messages[topic]
            elif op == _OP_SCHEMA:
                (sid,) = _U16.unpack_from(buf, start)
                name, p = _mcap_str(buf, start + 2, rend)
                enc, p = _mcap_str(buf, p, rend)
                if p + 4 > rend:
                    raise _Corrupt("schema data length past the end of its record")
                (n,) = _U32.unpack_from(buf, p)
                if p + 4 + n > rend:
                    raise _Corrupt("schema data past the end of its record")
                self.schemas[sid] = _Schema(sid, name, enc, bytes(buf[p + 4 : p + 4 + n]))


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


def _decode_json(data: bytes) -> Any:
    try:
        msg = json.loads(data)
    except (ValueError, UnicodeDecodeError) as e:
        raise _MsgError("<payload>", f"is not valid JSON ({e})", "a UTF-8 JSON object") from None
    if type(msg) is not dict:
        raise _MsgError("<payload>", f"is a JSON {_describe(msg)}", "a JSON object")
    return msg


def _ns_to_dict(obj: Any) -> Any:
    """mcap_ros2 messages (SimpleNamespace subclasses with __slots__) -> nested dicts."""
    if isinstance(obj, SimpleNamespace):
        slots = getattr(type(obj), "__slots__", ())
        keys = slots if slots else vars(obj).keys()
        return {k: _ns_to_dict(getattr(obj, k)) for k in keys if hasattr(obj, k)}
    if isinstance(obj, list) and obj and isinstance(obj[0], SimpleNamespace):
        return [_ns_to_dict(x) for x in obj]
    return obj


@dataclass
class _Codec:
    """How to decode one channel's messages into nested dicts of JSON-like values."""

    decode: Callable[[bytes], Any]
    family: str  # "json" or "ros2": which field layout the decoded message has
    check_types: bool  # JSON values may be any type; CDR values are typed by construction


def _make_codec(path: str, topic: str, schema: Any, channel: Any) -> _Codec:
    enc = channel.message_encoding
    if enc == "json":
        # MCAP allows schemaless JSON channels (schema id 0); a schema must be a JSON Schema.
        if schema is not None and schema.encoding != "jsonschema":
            raise RecordingError(
                f"JSON messages with schema encoding '{schema.encoding}'",
                path=path,
                topic=topic,
                expected="schema encoding 'jsonschema'",
            )
        return _Codec(_decode_json, "json", True)
    if enc == "cdr":
        if schema is None or schema.encoding != "ros2msg":
            raise RecordingError(
                f"CDR messages with schema encoding '{'' if schema is None else schema.encoding}'",
                path=path,
                topic=topic,
                expected="schema encoding 'ros2msg' with the definition embedded",
            )
        want = TOPIC_TYPES[topic]
        if _short_type(schema.name) != _short_type(want):
            raise RecordingError(
                f"message type '{schema.name}'", path=path, topic=topic, expected=f"'{want}'"
            )
        return _make_cdr_codec(path, topic, schema)
    raise RecordingError(
        f"unsupported message encoding '{enc}'",
        path=path,
        topic=topic,
        expected="'json' (schema encoding 'jsonschema') or 'cdr' (schema encoding 'ros2msg')",
    )


def _make_cdr_codec(path: str, topic: str, schema: Any) -> _Codec:
    try:
        text = schema.data.decode("utf-8")
    except UnicodeDecodeError:
        raise RecordingError("ros2msg schema is not UTF-8 text", path=path, topic=topic) from None
    generic: Callable[[bytes], Any] | None = None

    def generic_decode(data: bytes) -> Any:
        nonlocal generic
        if generic is None:
            from mcap_ros2.decoder import DecoderFactory

            try:
                generic = DecoderFactory().decoder_for("cdr", schema)
            except Exception as e:  # mcap_ros2 raises assorted errors for bad definitions
                raise RecordingError(
                    f"cannot parse the embedded ros2msg definition of '{schema.name}': {e}",
                    path=path,
                    topic=topic,
                ) from None
        try:
            return _ns_to_dict(generic(data))
        except Exception as e:
            raise _MsgError("<payload>", f"cannot be decoded as CDR ({e})") from None

    try:
        layout = _ros2_layout(schema.name, text)
    except Exception:
        layout = None  # let the generic decoder parse it (or report why it cannot)
    fast: Callable[[bytes], Any] | None = None
    if layout == _CANONICAL_LAYOUTS[TOPIC_TYPES[topic]]:
        if topic in _JOINT_FIELDS:
            fast = _FastJointDecoder(_JOINT_FIELDS[topic])
        else:
            fast = _fast_imu if topic == "/imu" else _fast_pose
    if fast is None:
        return _Codec(generic_decode, "ros2", False)

    def decode(data: bytes) -> Any:
        if not data.startswith(_CDR_LE):  # big-endian or other encapsulations: generic path
            return generic_decode(data)
        try:
            return fast(data)
        except (struct.error, ValueError, UnicodeDecodeError) as e:
            raise _MsgError("<payload>", f"CDR data is truncated or malformed ({e})") from None

    return _Codec(decode, "ros2", False)


def _describe(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return f"boolean {v!r}"
    if isinstance(v, (list, tuple)):
        return f"list of {len(v)}"
    if isinstance(v, dict):
        return "object"
    if isinstance(v, str):
        return f"string {v[:40]!r}"
    return f"{type(v).__name__} {v!r}"


def _get_path(msg: Any, path: Sequence[str]) -> Any:
    """Walk nested dicts; a missing field or a non-object parent is a _MsgError."""
    obj = msg
    for depth, key in enumerate(path):
        if type(obj) is not dict:
            raise _MsgError(".".join(path[:depth]), f"is {_describe(obj)}", "an object")
        obj = obj.get(key, _MISSING)
        if obj is _MISSING:
            raise _MsgError(".".join(path[: depth + 1]), "missing required field")
    return obj


def _stamp_ns(msg: dict, log_time: int) -> tuple[int, str]:
    """The message time in ns, and the field it came from (for error messages)."""
    try:  # the common, well-formed case in a few dict look-ups
        stamp = msg["header"]["stamp"]
        sec, nanosec = stamp["sec"], stamp["nanosec"]
        if type(sec) is int and type(nanosec) is int and 0 <= nanosec < _NS_PER_S:
            return sec * _NS_PER_S + nanosec, "header.stamp"
    except (KeyError, TypeError):
        pass
    header = msg.get("header", _MISSING)
    if header is _MISSING:
        return log_time, "log_time"
    stamp = _get_path(msg, ("header", "stamp"))
    if type(stamp) is not dict:
        raise _MsgError("header.stamp", f"is {_describe(stamp)}", "{'sec': int, 'nanosec': int}")
    sec = stamp.get("sec", _MISSING)
    nanosec = stamp.get("nanosec", _MISSING)
    for key, v in (("sec", sec), ("nanosec", nanosec)):
        if v is _MISSING:
            raise _MsgError(f"header.stamp.{key}", "missing required field", "an integer")
        if type(v) is not int:
            raise _MsgError(f"header.stamp.{key}", f"is {_describe(v)}", "an integer")
    raise _MsgError("header.stamp.nanosec", f"is {nanosec}", "0 <= nanosec < 1e9")


def _make_extractor(paths: Sequence[tuple[str, ...]]) -> Callable[[dict], list]:
    """A function msg -> [value at each path], fast for well-formed messages.

    Paths sharing a parent object are read from it in one go; any KeyError/TypeError sends
    the message through _get_path, which raises a _MsgError naming the bad field.
    """
    groups: list[tuple[tuple[str, ...], list[str]]] = []
    for path in paths:
        parent, key = path[:-1], path[-1]
        if groups and groups[-1][0] == parent:
            groups[-1][1].append(key)
        else:
            groups.append((parent, [key]))

    def extract(msg: dict) -> list:
        try:
            row: list = []
            for parent, keys in groups:
                obj = msg
                for k in parent:
                    obj = obj[k]
                row += [obj[k] for k in keys]
            return row
        except (KeyError, TypeError, IndexError):
            return [_get_path(msg, p) for p in paths]

    return extract


_EXTRACTORS = {key: _make_extractor(paths) for key, paths in _VECTOR_PATHS.items()}
_SEQ_TYPES = frozenset((list, tuple))


def _explain_joint_msg(msg: dict, fields: Sequence[str]) -> None:
    """Raise the _MsgError describing why a joint message is malformed."""
    names = msg.get("name", _MISSING)
    if names is _MISSING:
        raise _MsgError("name", "missing required field", "a list of joint names")
    if type(names) not in _SEQ_TYPES:
        raise _MsgError("name", f"is {_describe(names)}", "a list of joint names")
    n = len(names)
    for f in fields:
        v = msg.get(f, _MISSING)
        if v is _MISSING:
            raise _MsgError(f, "missing required field", f"a list of {n} numbers, one per name")
        if type(v) not in _SEQ_TYPES:
            raise _MsgError(f, f"is {_describe(v)}", "a list of numbers")
        if len(v) != n:
            raise _MsgError(f, f"has {len(v)} values but 'name' has {n} entries", "arrays of equal length")
    raise AssertionError("_explain_joint_msg called on a well-formed message")


def _fmt_ns(ns: int) -> str:
    sec, nsec = divmod(ns, _NS_PER_S)
    return f"{sec}.{nsec:09d} s"


def _ns_to_seconds(times_ns: list[int]) -> np.ndarray:
    """(T,) int ns -> (T,) float64 s; split sec/nsec so large epochs lose no more than needed."""
    t = np.asarray(times_ns, dtype=np.int64).reshape(-1)
    sec, nsec = np.divmod(t, _NS_PER_S)
    return sec.astype(np.float64) + nsec.astype(np.float64) * 1e-9


def _to_array(
    rows: list[Sequence[Any]], ncols: int, check_types: bool
) -> tuple[np.ndarray, dict[int, tuple[int, str]]]:
    """Rows of numbers -> ((T, ncols) float64, {row: (column, problem)} for the bad rows).

    The common case is one vectorised conversion and finiteness check; only if that fails do
    we look at elements one by one, to name the first bad one of each bad row. Bad rows are
    left as NaN in the array; the caller drops them or raises.
    """
    n = len(rows)
    arr = None
    if not check_types or set(map(type, itertools.chain.from_iterable(rows))) <= _NUM_TYPES:
        try:
            arr = np.array(rows, dtype=np.float64).reshape(n, ncols)
        except (TypeError, ValueError, OverflowError):
            arr = None  # e.g. an int too large for float64: find it below
    if arr is not None:
        finite = np.isfinite(arr)
        if finite.all():
            return arr, {}
        bad = {}
        for r in np.flatnonzero(~finite.all(axis=1)):
            c = int(np.flatnonzero(~finite[r])[0])
            v = arr[r, c]
            bad[int(r)] = (c, "is NaN" if np.isnan(v) else f"is {float(v)!r}")
        return arr, bad

    arr = np.full((n, ncols), np.nan)
    bad = {}
    for r, row in enumerate(rows):
        for c, v in enumerate(row):
            if type(v) not in _NUM_TYPES:
                bad[r] = (c, f"is {_describe(v)}")
                break
            try:
                fv = float(v)
            except OverflowError:
                bad[r] = (c, f"is {v!r}, out of float64 range")
                break
            if not math.isfinite(fv):
                bad[r] = (c, "is NaN" if math.isnan(fv) else f"is {fv!r}")
                break
        else:
            arr[r] = row
    return arr, bad


_FINITE = "a finite number (no NaN or inf)"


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

    def perm_id(self, names: Any) -> int:
        """Map a message's name list to the model's joint order (cached per distinct list)."""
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
        unknown = [n for n in names if n not in self.joint_index]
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
                t, tfield = _stamp_ns(msg, log_time)
                if last is not None and t <= last:
                    raise _MsgError(
                        tfield,
                        f"time {_fmt_ns(t)} is not after the previous message's {_fmt_ns(last)}",
                        "strictly increasing time within a topic",
                    )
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
                pid = self.perm_id(names)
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
        if keep is not None:
            time = time[keep]
            arrays = {f: a[keep] for f, a in arrays.items()}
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
                t, tfield = _stamp_ns(msg, log_time)
                if last is not None and t <= last:
                    raise _MsgError(
                        tfield,
                        f"time {_fmt_ns(t)} is not after the previous message's {_fmt_ns(last)}",
                        "strictly increasing time within a topic",
                    )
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
        if keep is not None:
            time, arr = time[keep], arr[keep]
        return time, arr


def _parse_floats(path: str, md: dict[str, str], key: str, n: int, what: str) -> np.ndarray:
    where = f"metadata '{METADATA_NAME}'"
    text = md.get(key)
    if text is None:
        raise RecordingError(
            "missing required key for setup 'fixed_base'",
            path=path,
            where=where,
            field=key,
            expected=f'"{what}"',
        )
    try:
        vals = np.array([float(x) for x in text.split()], dtype=np.float64)
    except ValueError:
        vals = None
    if vals is None or vals.shape != (n,) or not np.isfinite(vals).all():
        raise RecordingError(
            f"is {text!r}",
            path=path,
            where=where,
            field=key,
            expected=f'{n} finite numbers separated by spaces, "{what}"',
        )
    return vals


def _parse_metadata(path: str, records: list[Any]) -> dict[str, Any]:
    where = f"metadata '{METADATA_NAME}'"
    mine = [m for m in records if m.name == METADATA_NAME]
    if not mine:
        raise RecordingError(
            f"missing metadata record '{METADATA_NAME}'"
            + (f" (found {sorted({m.name for m in records})})" if records else ""),
            path=path,
            expected="one MCAP metadata record with keys format_version, robot, setup, control",
        )
    if len(mine) > 1:
        raise RecordingError(
            f"{len(mine)} metadata records named '{METADATA_NAME}'", path=path, expected="one"
        )
    md = dict(mine[0].metadata)
    for key in ("format_version", "robot", "setup", "control"):
        if key not in md:
            raise RecordingError("missing required key", path=path, where=where, field=key)
    if md["format_version"] != FORMAT_VERSION:
        raise RecordingError(
            f"unsupported format version {md['format_version']!r}",
            path=path,
            where=where,
            field="format_version",
            expected=repr(FORMAT_VERSION),
        )
    if not md["robot"].strip():
        raise RecordingError("is empty", path=path, where=where, field="robot", expected="an asset name")
    if md["setup"] not in SETUPS:
        raise RecordingError(
            f"is {md['setup']!r}", path=path, where=where, field="setup", expected=f"one of {SETUPS}"
        )
    if md["control"] not in CONTROLS:
        raise RecordingError(
            f"is {md['control']!r}",
            path=path,
            where=where,
            field="control",
            expected=f"one of {CONTROLS}",
        )
    out: dict[str, Any] = {
        "robot": md["robot"],
        "setup": md["setup"],
        "control": md["control"],
        "description": md.get("description", ""),
        "base_pos": None,
        "base_quat": None,
    }
    # A floating-base recording may still carry a nominal base pose; fixed_base needs one.
    if md["setup"] == "fixed_base" or "base_pos" in md:
        out["base_pos"] = _parse_floats(path, md, "base_pos", 3, "x y z")
    if md["setup"] == "fixed_base" or "base_quat" in md:
        quat = _parse_floats(path, md, "base_quat", 4, "w x y z")
        if abs(np.linalg.norm(quat) - 1.0) > 1e-3:
            raise RecordingError(
                f"is {md['base_quat']!r}, norm {np.linalg.norm(quat):.6g}",
                path=path,
                where=where,
                field="base_quat",
                expected="a unit quaternion w x y z",
            )
        out["base_quat"] = quat
    return out


def read_recording(
    path: str | os.PathLike,
    joint_names: Sequence[str] | None = None,
    skip_bad: bool = False,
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
    if not os.path.exists(p):
        raise RecordingError("no such file", path=p)
    if not os.path.isfile(p):
        raise RecordingError("is not a regular file", path=p)

    reader = _Reader(p, joint_names, skip_bad)
    scan = _McapScan(p, TOPIC_TYPES)
    try:
        scan.run()
    except OSError as e:
        raise RecordingError(f"cannot be read ({e.strerror or e})", path=p) from None
    meta = _parse_metadata(p, scan.metadata)
    entries = scan.messages
    for cid, channel in scan.channels.items():
        if channel.topic in TOPIC_TYPES:
            schema = scan.schemas.get(channel.schema_id) if channel.schema_id else None
            reader.codecs[cid] = _make_codec(p, channel.topic, schema, channel)
    all_topics = scan.topics
    for topic in _REQUIRED_TOPICS:
        if not entries[topic]:
            present = "present but has no messages" if topic in all_topics else "missing"
            raise RecordingError(
                f"required topic is {present} (topics in file: {sorted(all_topics)})",
                path=p,
                topic=topic,
            )

    # /joint_states first: without joint_names, its first good message defines the order.
    js_time, js = reader.read_joint_topic("/joint_states", entries["/joint_states"])
    jc_time, jc = reader.read_joint_topic("/joint_commands", entries["/joint_commands"])
    imu = base_pose = None
    if entries["/imu"]:
        t, v = reader.read_vector_topic("/imu", entries["/imu"])
        if len(t):
            imu = ImuSamples(t, v[:, 0:4].copy(), v[:, 4:7].copy(), v[:, 7:10].copy())
    if entries["/base_pose"]:
        t, v = reader.read_vector_topic("/base_pose", entries["/base_pose"])
        if len(t):
            base_pose = BasePoses(t, v[:, 0:3].copy(), v[:, 3:7].copy())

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


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


def _fmt_floats(v: np.ndarray) -> str:
    """Space-separated floats that parse back to the same float64 (repr is exact)."""
    return " ".join(repr(float(x)) for x in v)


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
        md = {
            "format_version": FORMAT_VERSION,
            "robot": robot,
            "setup": setup,
            "control": control,
        }
        for key, value, n in (("base_pos", base_pos, 3), ("base_quat", base_quat, 4)):
            if value is None:
                if setup == "fixed_base":
                    raise ValueError(f"setup 'fixed_base' needs {key}")
                continue
            v = np.asarray(value, dtype=np.float64).reshape(-1)
            if v.shape != (n,) or not np.isfinite(v).all():
                raise ValueError(f"{key} must be {n} finite numbers, got {value!r}")
            if key == "base_quat" and abs(np.linalg.norm(v) - 1.0) > 1e-3:
                raise ValueError(f"base_quat must be a unit quaternion w x y z, got {value!r}")
            md[key] = _fmt_floats(v)
        if description:
            md["description"] = str(description)

        self.path = str(path)
        self.encoding = encoding
        self._J = len(self.joint_names)
        self._last: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._closed = False
        self._file = open(self.path, "wb")
        try:
            self._mcap = McapWriter(self._file, compression=CompressionType.ZSTD)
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
    J = len(rec.joint_names)
    topics: list[tuple[str, np.ndarray, Callable[[RecordingWriter, float, int], None]]] = []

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

    for topic, tt, _ in topics:
        # Checked here, not only by the writer: the merge below would silently sort them.
        bad = np.flatnonzero(~(np.diff(tt) > 0))
        if len(bad):
            i = int(bad[0]) + 1
            raise ValueError(
                f"{topic}: sample {i}: time {tt[i]!r} s is not after the previous sample's "
                f"{tt[i - 1]!r} s (times must strictly increase per topic)"
            )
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
