"""Dataclass configs with ``key=value`` overrides.

Configs are plain (nested) dataclasses and dicts of dataclasses, so a task's config reads like
code and can hold term functions. Overrides from the command line use OmegaConf's grammar for
values (``1``, ``1.5``, ``true``, ``[1, 2]``, ``null``) and are checked against the field's
annotated type; an unknown key or a wrongly typed value raises ``ConfigError`` listing the valid
choices.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable
from typing import Any

from omegaconf import OmegaConf


class ConfigError(ValueError):
    """A bad override: names the key, what was given and what was expected."""


def parse_overrides(args: list[str]) -> list[tuple[str, Any]]:
    """``["a.b=1", "c=x"]`` -> ``[("a.b", 1), ("c", "x")]`` with typed values."""
    out = []
    for arg in args:
        if "=" not in arg:
            raise ConfigError(f"argument {arg!r}: expected key=value")
        key, raw = arg.split("=", 1)
        if not key:
            raise ConfigError(f"argument {arg!r}: empty key")
        try:
            value = OmegaConf.to_container(OmegaConf.from_dotlist([f"v={raw}"]))["v"]
        except Exception as e:  # OmegaConf grammar errors have long internal messages
            raise ConfigError(f"{key}: cannot parse value {raw!r}: {str(e).splitlines()[0]}") from e
        out.append((key, value))
    return out


def apply_overrides(root: Any, overrides: list[tuple[str, Any]], aliases: dict[str, str] | None = None) -> None:
    """Set each dotted key on ``root`` (a dataclass), in place, with type checks."""
    aliases = aliases or {}
    for key, value in overrides:
        path = key
        for short, full in aliases.items():
            if path == short or path.startswith(short + "."):
                path = full + path[len(short):]
                break
        _set(root, path.split("."), value, key)


def _set(node: Any, parts: list[str], value: Any, key: str) -> None:
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        where = ".".join(parts[:i]) or "<root>"
        if dataclasses.is_dataclass(node):
            fields = {f.name: f for f in dataclasses.fields(node)}
            if part not in fields:
                raise ConfigError(f"{key}: unknown key {part!r} in {where}; valid: {sorted(fields)}")
            hint = typing.get_type_hints(type(node)).get(part, Any)
            if last:
                setattr(node, part, _coerce(value, hint, key))
                return
            child = getattr(node, part)
            if child is None:
                raise ConfigError(f"{key}: {'.'.join(parts[: i + 1])} is not set, so it has no sub-keys")
            node = child
        elif isinstance(node, dict):
            if part not in node:
                raise ConfigError(f"{key}: unknown key {part!r} in {where}; valid: {sorted(node)}")
            if last:
                node[part] = _coerce(value, _hint_from_value(node[part]), key)
                return
            node = node[part]
        else:
            raise ConfigError(f"{key}: {where} is a {type(node).__name__}, it has no sub-keys")


def _hint_from_value(old: Any) -> Any:
    """The type a dict entry (a term's params) keeps, read off its current value: a pair of floats
    takes ``[1, 2]`` from the command line as ``(1.0, 2.0)``, as a dataclass field typed
    ``tuple[float, float]`` would."""
    if old is None:
        return Any
    if isinstance(old, tuple) and old:
        return tuple[tuple(_hint_from_value(v) for v in old)]
    if isinstance(old, list) and old:
        return list[_hint_from_value(old[0])]
    return type(old)


def _coerce(value: Any, hint: Any, key: str) -> Any:
    """``value`` converted to ``hint`` where that is lossless, else ConfigError."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if hint is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for option in args:
            if option is type(None):
                continue
            try:
                return _coerce(value, option, key)
            except ConfigError as e:
                errors.append(str(e))
        specific = [e for e in errors if "cannot be set" in e or "group of settings" in e]
        raise ConfigError(specific[0] if specific else f"{key}: expected {_type_name(hint)}, got {value!r}")
    if hint is bool:
        if isinstance(value, bool):
            return value
    elif hint is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif hint is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif hint is str:
        if isinstance(value, (str, int, float)) and not isinstance(value, bool):
            return str(value)
    elif origin in (list, tuple):
        if isinstance(value, (list, tuple)):
            if origin is tuple and args and args[-1] is not Ellipsis:
                if len(value) != len(args):
                    raise ConfigError(f"{key}: expected {len(args)} values ({_type_name(hint)}), got {value!r}")
                return tuple(_coerce(v, a, key) for v, a in zip(value, args))
            inner = args[0] if args else Any
            return origin(_coerce(v, inner, key) for v in value)
    elif origin is dict:
        if isinstance(value, dict):
            return dict(value)
    elif origin is Callable or hint is Callable:
        raise ConfigError(f"{key}: a function cannot be set from the command line")
    elif dataclasses.is_dataclass(hint):
        raise ConfigError(f"{key}: is a group of settings; set its fields, e.g. {key}.<field>=...")
    elif isinstance(hint, type):
        if isinstance(value, hint):
            return value
    raise ConfigError(f"{key}: expected {_type_name(hint)}, got {value!r} ({type(value).__name__})")


def _type_name(hint: Any) -> str:
    return getattr(hint, "__name__", None) or str(hint).replace("typing.", "")


def to_dict(cfg: Any) -> Any:
    """A YAML/JSON-friendly copy of a config (functions become 'module:name')."""
    if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        return {f.name: to_dict(getattr(cfg, f.name)) for f in dataclasses.fields(cfg)}
    if isinstance(cfg, dict):
        return {str(k): to_dict(v) for k, v in cfg.items()}
    if isinstance(cfg, (list, tuple)):
        return [to_dict(v) for v in cfg]
    if callable(cfg):
        return f"{getattr(cfg, '__module__', '?')}:{getattr(cfg, '__qualname__', repr(cfg))}"
    return cfg
