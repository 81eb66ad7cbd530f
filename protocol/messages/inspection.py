"""Inspection (thesis ch. 2, watchman routes): the route one robot follows and its report."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Final

import numpy as np
import numpy.typing as npt

from protocol.errors import FieldError
from protocol.messages._checks import (
    MAX_PATH_POINTS,
    check_id,
    finite,
    non_negative,
    points,
    same_fields,
    sorted_ids,
    travelled_path,
)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Route:
    """A whole route for one agent: follow ``path_xy`` (n, 2) and capture at the stops.

    ``stops`` are indices into ``path_xy`` where the camera is triggered facing
    ``stop_yaw_rad``; ``stop_ids`` name the viewpoints they are (for reports and logs).
    """

    plan_id: int
    agent_id: str
    path_xy: npt.NDArray[np.float64]
    stops: npt.NDArray[np.uint32]
    stop_yaw_rad: npt.NDArray[np.float64]
    stop_ids: npt.NDArray[np.uint32]

    ARRAY_DTYPES: ClassVar[dict[str, str]] = {
        "path_xy": "<f8",
        "stops": "<u4",
        "stop_yaw_rad": "<f8",
        "stop_ids": "<u4",
    }

    def __post_init__(self) -> None:
        check_id(self.agent_id)
        if self.plan_id < 0:
            raise FieldError(f"plan_id must be >= 0, got {self.plan_id}")
        object.__setattr__(self, "path_xy", points("path_xy", self.path_xy))
        n = self.path_xy.shape[0]
        if n == 0 or n > MAX_PATH_POINTS:
            raise FieldError(f"a route holds 1 to {MAX_PATH_POINTS} points, got {n}")
        if not bool(np.isfinite(self.path_xy).all()):
            raise FieldError("path_xy must hold finite coordinates")
        k = self.stops.shape
        if self.stops.ndim != 1 or self.stop_yaw_rad.shape != k or self.stop_ids.shape != k:
            raise FieldError("stops, stop_yaw_rad and stop_ids must be 1-D of equal length")
        if self.stops.size and int(self.stops.max()) >= n:
            raise FieldError(f"stop index {int(self.stops.max())} is past the path's {n} points")
        if self.stops.size > 1 and not bool(np.all(self.stops[1:] >= self.stops[:-1])):
            raise FieldError("stops must be in path order")
        if not bool(np.isfinite(self.stop_yaw_rad).all()):
            raise FieldError("stop_yaw_rad must be finite")

    @property
    def length_m(self) -> float:
        """Length of the polyline."""
        return float(np.linalg.norm(np.diff(self.path_xy, axis=0), axis=1).sum())

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Route):
            return NotImplemented
        return same_fields(self, other, ("plan_id", "agent_id"), tuple(self.ARRAY_DTYPES))

    __hash__ = None  # type: ignore[assignment]  # holds arrays: not hashable


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class InspectionReport:
    """What one robot did with route ``plan_id``: how far it went and which targets it saw.

    ``path_xy`` is the (n, 2) polyline it actually travelled; ``seen_ids`` are the ids of
    the targets its camera saw at the stops, sorted.
    """

    plan_id: int
    agent_id: str
    epoch: int
    distance_m: float
    x_m: float
    y_m: float
    yaw_rad: float = 0.0
    stamp_s: float = 0.0
    path_xy: npt.NDArray[np.float32] = field(
        default_factory=lambda: np.zeros((0, 2), dtype=np.float32)
    )
    seen_ids: npt.NDArray[np.uint32] = field(default_factory=lambda: np.zeros(0, dtype=np.uint32))

    ARRAY_DTYPES: ClassVar[dict[str, str]] = {"path_xy": "<f4", "seen_ids": "<u4"}

    def __post_init__(self) -> None:
        check_id(self.agent_id)
        if self.plan_id < 0 or self.epoch < 0:
            raise FieldError(f"plan_id and epoch must be >= 0, got {self.plan_id}, {self.epoch}")
        non_negative("distance_m", self.distance_m)
        for name in ("x_m", "y_m", "yaw_rad", "stamp_s"):
            finite(name, getattr(self, name))
        object.__setattr__(self, "path_xy", travelled_path("path_xy", self.path_xy))
        sorted_ids("seen_ids", self.seen_ids)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, InspectionReport):
            return NotImplemented
        return same_fields(self, other, _INSPECTION_SCALARS, ("path_xy", "seen_ids"))

    __hash__ = None  # type: ignore[assignment]  # holds arrays: not hashable


_INSPECTION_SCALARS: Final = (
    "plan_id",
    "agent_id",
    "epoch",
    "distance_m",
    "x_m",
    "y_m",
    "yaw_rad",
    "stamp_s",
)
