"""Message definitions: the schemas the writer embeds, and the ros2msg layout parser.

The writer embeds ``ROS2_SCHEMAS`` (ros2msg text, concatenated with its dependencies the way
rosbag2 does) or ``JSON_SCHEMAS`` (JSON Schema) in every file. The reader flattens a file's
embedded ros2msg definition with :func:`_ros2_layout`; where it equals the layout of our own
schema (``_CANONICAL_LAYOUTS``), the fast CDR codec of :mod:`.cdr` reads that channel.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from legged_lab.io.recording.spec import _JOINT_FIELDS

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
