"""Loading ``...Config`` dataclasses from TOML files.

A table's keys are the dataclass's field names; a missing key keeps its default, an
unknown key is an error naming the known ones, and a nested dataclass field is a nested
table. Values are checked by the dataclass itself (``__post_init__``).
"""

from __future__ import annotations

import dataclasses
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, TypeVar, get_args, get_origin, get_type_hints

from protocol.errors import ProtocolError


class ConfigError(ProtocolError):
    """A configuration file is missing, not TOML, or holds unknown keys or bad values."""


T = TypeVar("T")


def load_config(cls: type[T], path: str | Path) -> T:
    """Build ``cls`` from the TOML file at ``path``."""
    return config_from_mapping(cls, read_toml(path), where=str(path))


def read_toml(path: str | Path) -> dict[str, Any]:
    """The tables of the TOML file at ``path``.

    Raises:
        ConfigError: the file cannot be read or is not TOML.
    """
    try:
        with Path(path).open("rb") as handle:
            return tomllib.load(handle)
    except OSError as exc:
        raise ConfigError(f"cannot read config file {path}: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from exc


def config_from_mapping(cls: type[T], data: dict[str, Any], *, where: str) -> T:
    """Build ``cls`` from a mapping of field names (nested dataclasses from sub-mappings)."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(
            f"{where}: unknown key(s) {unknown} for {cls.__name__}; known: {sorted(fields)}"
        )
    hints = get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        kwargs[name] = _convert(hints[name], value, where=f"{where}: {cls.__name__}.{name}")
    try:
        return cls(**kwargs)
    except (ValueError, TypeError, ProtocolError) as exc:
        raise ConfigError(f"{where}: {exc}") from exc
    except Exception as exc:
        # Each package validates with its own error root; all of them mean "bad value" here.
        raise ConfigError(f"{where}: {exc}") from exc


def _convert(hint: Any, value: Any, *, where: str) -> Any:
    origin = get_origin(hint)
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise ConfigError(f"{where} must be a table")
        return config_from_mapping(hint, value, where=where)
    if origin is tuple:
        if not isinstance(value, list):
            raise ConfigError(f"{where} must be an array")
        args = get_args(hint)
        inner = args[0] if args else Any
        return tuple(_convert(inner, v, where=where) for v in value)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in get_args(hint) if a is not type(None)]
        return _convert(options[0], value, where=where) if options else value
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if hint in (int, float, str, bool) and not isinstance(value, hint):
        raise ConfigError(f"{where} must be {hint.__name__}, got {type(value).__name__}")
    if hint is int and isinstance(value, bool):
        raise ConfigError(f"{where} must be int, got bool")
    return value
