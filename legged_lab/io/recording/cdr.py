"""Fast CDR codec for the standard message layouts (little-endian plain CDR, as ROS 2 writes it).

The reader uses the decoders (``struct`` on whole arrays) for channels whose embedded definition
has the standard layout (see :mod:`.schema`); the generic ``mcap_ros2`` decoder reads one float
at a time. The writer serializes with :class:`_CdrOut`. Both are byte-identical to
``mcap_ros2``'s.

CDR aligns each primitive to its size, counted from the end of the 4-byte encapsulation header;
strings and sequences are a uint32 length followed by the data (strings include a terminating
NUL). The ``_cdr_*`` helpers return the value and the new offset.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np

from legged_lab.io.recording.spec import _NS_PER_S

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
