"""Task registry: ``register(name, env_cfg, agent_cfg)``; tasks are found through entry points.

A package adds tasks by declaring, in its pyproject, an entry point in the group
``legged_lab.tasks`` that names a module; importing that module calls ``register``. Robots are
found the same way (``legged_lab.robots``, see :mod:`legged_lab.robots`), so the core never
imports the packages that fill it.
"""

from __future__ import annotations

import importlib.metadata
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "legged_lab.tasks"


@dataclass
class TaskSpec:
    name: str
    env_cfg: Callable[[], Any]
    """Factory of a fresh EnvCfg."""
    agent_cfg: Callable[[], Any]
    """Factory of a fresh AgentCfg."""
    description: str = ""


_TASKS: dict[str, TaskSpec] = {}
_loaded = False


def register(name: str, env_cfg: Callable[[], Any], agent_cfg: Callable[[], Any], description: str = "") -> None:
    if name in _TASKS and _TASKS[name].env_cfg is not env_cfg:
        raise ValueError(f"task {name!r} is registered twice")
    _TASKS[name] = TaskSpec(name, env_cfg, agent_cfg, description)


def load_entry_points(group: str, what: str) -> None:
    """Import every module named by an entry point of ``group``; one that fails is logged and skipped."""
    for ep in importlib.metadata.entry_points(group=group):
        try:
            ep.load()
        except Exception as e:  # one broken plugin must not hide the others
            log.warning("%s entry point %s (%s) failed to load: %s", what, ep.name, ep.value, e)


def _load_entry_points() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    load_entry_points(ENTRY_POINT_GROUP, "task")


def names() -> list[str]:
    _load_entry_points()
    return sorted(_TASKS)


def get(name: str) -> TaskSpec:
    _load_entry_points()
    if name not in _TASKS:
        raise KeyError(f"unknown task {name!r}; registered tasks: {', '.join(sorted(_TASKS)) or 'none'}")
    return _TASKS[name]
