"""The decoder of each channel: JSON, the fast CDR codec, or the generic ``mcap_ros2`` decoder.

:func:`_make_codec` checks a channel's encodings and message type against the format and
returns a :class:`_Codec` that turns one message's bytes into nested dicts of JSON-like
values. CDR channels whose embedded definition has the standard layout use :mod:`.cdr`;
any other definition is decoded by ``mcap_ros2`` (imported only then).
"""

from __future__ import annotations

import json
import struct
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

from legged_lab.io.recording.cdr import _CDR_LE, _fast_imu, _fast_pose, _FastJointDecoder
from legged_lab.io.recording.errors import RecordingError, _describe, _MsgError
from legged_lab.io.recording.schema import _CANONICAL_LAYOUTS, _ros2_layout, _short_type
from legged_lab.io.recording.spec import _JOINT_FIELDS, TOPIC_TYPES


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
