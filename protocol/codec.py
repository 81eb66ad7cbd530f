"""The msgpack wire codec with a schema version.

A payload is the msgpack array ``[SCHEMA_VERSION, type_name, {field: value}]``. Scalars are
checked against the dataclass annotations (``bool`` is not accepted for a number, an
``int`` is for a ``float``); numpy array fields travel as raw little-endian bytes with the
dtype the class declares in ``ARRAY_DTYPES``, which keeps a million-cell map delta a few
megabytes that decode without a Python loop.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Callable
from typing import Any, Final, TypeVar, get_args, get_origin, get_type_hints

import msgpack
import numpy as np

from protocol.errors import (
    DecodeError,
    FieldError,
    OversizedError,
    ProtocolError,
    SchemaVersionError,
    UnknownMessageError,
)
from protocol.grid import GridGeometry
from protocol.messages import MESSAGE_TYPES, Message

#: 2: AgentStatus gained world_id, zid, last_iteration; CoordStatus epoch; Refusal.
#: 3: Assignment gained issuer and epoch (the planning authority); AgentStatus
#: planner_epoch, planner_issuer and team; TeamMembership.
SCHEMA_VERSION: Final = 3
#: Largest payload the decoder looks at.
MAX_PAYLOAD_BYTES: Final = 128 * 1024 * 1024

_BY_NAME: Final[dict[str, type[Message]]] = {cls.__name__: cls for cls in MESSAGE_TYPES}

M = TypeVar("M", bound=Message)
Converter = Callable[[str, Any], Any]


@dataclasses.dataclass(frozen=True, slots=True)
class _Field:
    """How one field travels: its name, how to check/convert it, and whether it is needed."""

    name: str
    convert: Converter
    required: bool
    kind: str  # "scalar", "array", "geometry" or "tuple"
    dtype: str = ""


def _check_bool(where: str, value: Any) -> Any:
    if not isinstance(value, bool):
        raise FieldError(f"{where} must be a boolean, got {type(value).__name__}")
    return value


def _check_int(where: str, value: Any) -> Any:
    if not isinstance(value, int) or isinstance(value, bool):
        raise FieldError(f"{where} must be an integer, got {type(value).__name__}")
    return value


def _check_float(where: str, value: Any) -> Any:
    if isinstance(value, float):
        return value
    if not isinstance(value, int) or isinstance(value, bool):
        raise FieldError(f"{where} must be a number, got {type(value).__name__}")
    return float(value)


def _check_str(where: str, value: Any) -> Any:
    if not isinstance(value, str):
        raise FieldError(f"{where} must be a string, got {type(value).__name__}")
    return value


def _check_str_tuple(where: str, value: Any) -> Any:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise FieldError(f"{where} must be a list of strings")
    return tuple(value)


def _check_geometry(where: str, value: Any) -> Any:
    if not isinstance(value, dict):
        raise FieldError(f"{where} must be a map of grid geometry fields")
    return _build(GridGeometry, value)


def _literal(allowed: tuple[Any, ...]) -> Converter:
    def check(where: str, value: Any) -> Any:
        if value not in allowed:
            raise FieldError(f"{where} must be one of {allowed}, got {value!r}")
        return value

    return check


def _array(dtype: str) -> Converter:
    itemsize = np.dtype(dtype).itemsize
    native = np.dtype(dtype).newbyteorder("=")

    def check(where: str, value: Any) -> Any:
        if not isinstance(value, bytes):
            raise FieldError(f"{where} must be packed bytes, got {type(value).__name__}")
        if len(value) % itemsize:
            raise FieldError(f"{where} holds {len(value)} bytes, not a multiple of {itemsize}")
        return np.frombuffer(value, dtype=dtype).astype(native, copy=False)

    return check


_SCALARS: Final[dict[Any, Converter]] = {
    bool: _check_bool,
    int: _check_int,
    float: _check_float,
    str: _check_str,
}


def _plan(cls: type[Any]) -> tuple[_Field, ...]:
    hints = get_type_hints(cls)
    arrays: dict[str, str] = getattr(cls, "ARRAY_DTYPES", {})
    plan: list[_Field] = []
    for f in dataclasses.fields(cls):
        required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        hint = hints[f.name]
        origin = get_origin(hint)
        if f.name in arrays:
            field = _Field(f.name, _array(arrays[f.name]), required, "array", arrays[f.name])
        elif hint is GridGeometry:
            field = _Field(f.name, _check_geometry, required, "geometry")
        elif origin is typing.Literal:
            field = _Field(f.name, _literal(get_args(hint)), required, "scalar")
        elif origin is tuple:
            field = _Field(f.name, _check_str_tuple, required, "tuple")
        elif hint in _SCALARS:
            field = _Field(f.name, _SCALARS[hint], required, "scalar")
        else:
            raise TypeError(f"{cls.__name__}.{f.name}: no wire form for {hint!r}")
        plan.append(field)
    return tuple(plan)


_PLANS: Final[dict[type[Any], tuple[_Field, ...]]] = {
    cls: _plan(cls) for cls in (*MESSAGE_TYPES, GridGeometry)
}
_NAMES: Final[dict[type[Any], frozenset[str]]] = {
    cls: frozenset(f.name for f in plan) for cls, plan in _PLANS.items()
}


def _fields_of(obj: Any) -> dict[str, Any]:
    body: dict[str, Any] = {}
    for f in _PLANS[type(obj)]:
        value = getattr(obj, f.name)
        if f.kind == "scalar":
            body[f.name] = value
        elif f.kind == "array":
            # msgpack packs a contiguous buffer as the bin of its bytes, the same bytes as
            # ``tobytes()`` gives: packing the array's memoryview spares copying it into a
            # new bytes object first (2.3 vs 0.09 ms for a 1.2 MB index array).
            body[f.name] = np.ascontiguousarray(value, dtype=f.dtype).data
        elif f.kind == "geometry":
            body[f.name] = _fields_of(value)
        else:
            body[f.name] = list(value)
    return body


def encode(message: Message) -> bytes:
    """Serialise a message to its wire payload."""
    packed: bytes = msgpack.packb([SCHEMA_VERSION, type(message).__name__, _fields_of(message)])
    return packed


def decode(payload: bytes | bytearray | memoryview, expected: type[M] | None = None) -> M:
    """Parse a wire payload into a validated message.

    Args:
        payload: the bytes received.
        expected: if given, the message must be of this type.

    Raises:
        ProtocolError: a subclass naming what is wrong (DecodeError, SchemaVersionError,
            UnknownMessageError, FieldError, OversizedError).
    """
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise OversizedError(f"payload of {len(payload)} bytes exceeds {MAX_PAYLOAD_BYTES}")
    try:
        envelope = msgpack.unpackb(payload, raw=False, strict_map_key=True, use_list=True)
    except (
        ValueError,
        TypeError,
        msgpack.ExtraData,
        msgpack.FormatError,
        msgpack.StackError,
    ) as exc:
        raise DecodeError(f"payload is not valid msgpack ({type(exc).__name__}: {exc})") from exc
    if not isinstance(envelope, list) or len(envelope) != 3:
        raise DecodeError("payload must be a msgpack array [version, type, fields]")
    version, name, body = envelope
    if version != SCHEMA_VERSION or isinstance(version, bool):
        raise SchemaVersionError(
            f"schema version {version!r} is not supported (this build reads {SCHEMA_VERSION})"
        )
    if not isinstance(name, str) or name not in _BY_NAME:
        raise UnknownMessageError(f"unknown message type {name!r}")
    cls = _BY_NAME[name]
    if expected is not None and cls is not expected:
        raise UnknownMessageError(f"expected a {expected.__name__}, got a {name}")
    if not isinstance(body, dict):
        raise DecodeError(f"{name} fields must be a msgpack map")
    message: M = _build(cls, body)
    return message


def _build(cls: type[Any], body: dict[str, Any]) -> Any:
    if not _NAMES[cls].issuperset(body):
        unknown = sorted(map(str, set(body) - _NAMES[cls]))
        raise FieldError(f"{cls.__name__} has no field(s) {unknown}")
    kwargs: dict[str, Any] = {}
    for f in _PLANS[cls]:
        if f.name in body:
            kwargs[f.name] = f.convert(f"{cls.__name__}.{f.name}", body[f.name])
        elif f.required:
            raise FieldError(f"{cls.__name__}.{f.name} is missing")
    try:
        return cls(**kwargs)
    except ProtocolError:
        raise
    except (ValueError, TypeError) as exc:
        raise FieldError(f"{cls.__name__}: {exc}") from exc
