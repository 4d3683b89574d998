"""Errors of the recording reader and writer, and how a bad value is described in them."""

from __future__ import annotations

import os
from typing import Any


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


def _describe(v: Any) -> str:
    """A short description of a bad value for an error message, e.g. ``string 'abc'``."""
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
