"""Field checks shared by the message types: each raises a FieldError that says what to fix."""

from __future__ import annotations

import math
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from protocol.errors import FieldError, OversizedError
from protocol.keys import CHUNK_PATTERN

#: Longest path carried by one message.
MAX_PATH_POINTS: Final = 1_000_000


def finite(name: str, value: float) -> None:
    """``value`` must be a finite number."""
    if not math.isfinite(value):
        raise FieldError(f"{name} must be a finite number, got {value}")


def non_negative(name: str, value: float) -> None:
    """``value`` must be a finite number >= 0."""
    finite(name, value)
    if value < 0:
        raise FieldError(f"{name} must be >= 0, got {value}")


def member(name: str, value: str, allowed: tuple[str, ...]) -> None:
    """``value`` must be one of ``allowed``."""
    if value not in allowed:
        raise FieldError(f"{name} must be one of {allowed}, got {value!r}")


def check_id(value: str, name: str = "agent_id") -> None:
    """``value`` must be an id that fits one key chunk."""
    if not (isinstance(value, str) and CHUNK_PATTERN.fullmatch(value)):
        raise FieldError(f"{name} must be 1-64 letters, digits, '_' or '-', got {value!r}")


def points(name: str, path: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """``path`` as an (n, 2) array of (x, y) pairs; it must hold an even count of numbers."""
    if path.size % 2:
        raise FieldError(f"{name} must hold (x, y) pairs, got {path.size} numbers")
    return path if path.ndim == 2 else path.reshape(-1, 2)


def travelled_path(name: str, path: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    """A reported path checked and shaped (n, 2): float32, finite, at most MAX_PATH_POINTS."""
    if path.dtype != np.float32:
        raise FieldError(f"{name} must be float32, got {path.dtype}")
    pairs = points(name, path)
    if pairs.shape[0] > MAX_PATH_POINTS:
        raise OversizedError(f"{name} holds at most {MAX_PATH_POINTS} points")
    if not bool(np.isfinite(pairs).all()):
        raise FieldError(f"{name} must hold finite coordinates")
    return pairs


def sorted_ids(name: str, ids: npt.NDArray[Any]) -> None:
    """``ids`` must be a 1-D uint32 array, strictly increasing."""
    if ids.dtype != np.uint32 or ids.ndim != 1:
        raise FieldError(f"{name} must be a 1-D uint32 array of ids")
    if ids.size > 1 and not bool(np.all(ids[1:] > ids[:-1])):
        raise FieldError(f"{name} must be strictly increasing (sorted, no repeats)")


def same_fields(a: object, b: object, scalars: tuple[str, ...], arrays: tuple[str, ...]) -> bool:
    """Equality of two messages holding arrays: scalars by ``==``, arrays element-wise."""
    return all(getattr(a, n) == getattr(b, n) for n in scalars) and all(
        np.array_equal(getattr(a, n), getattr(b, n)) for n in arrays
    )
