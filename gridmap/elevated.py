"""The elevated layer: what is known of the surfaces above the floor (tables, desks), per cell.

Dewan et al. 2013 §III-A split the workspace into the floor area F, mapped by UGVs, and the
area A above obstacles such as desks and tables, mapped by MAVs with a down-facing sensor
(§III-B); A and F are disjoint. An :class:`ElevatedMap` is aligned cell for cell with the
floor :class:`~gridmap.occupancy.OccupancyMap` (same :class:`~protocol.grid.GridGeometry`)
and holds, per cell:

- ``states``: :data:`UNKNOWN` (-1, not seen from above), :data:`NO_SURFACE` (0, seen: no
  elevated surface there: floor, or a wall) or :data:`SURFACE` (100, an elevated surface
  mapped by a down-facing sensor). The values are the ROS ones, so the state array travels
  in a :class:`~protocol.messages.MapDelta` of layer ``"elevated"`` unchanged.
- ``heights_m``: the surface's height above the floor where ``SURFACE``, 0 elsewhere.
- ``detected``: a horizontal sonar saw an elevated region there (§III-B); with
  ``states != SURFACE`` the cell is *detected but unmapped*, what passive MAV frontiers
  are built from.

Maps merge by a cell-wise join, as :mod:`gridmap.replica` merges floor maps: ``max`` of the
state (UNKNOWN < NO_SURFACE < SURFACE), ``max`` of the height, ``or`` of ``detected``. Each
is a join of a semilattice, so their product is one too: commutative, associative and
idempotent, and a map is the same whatever order observations arrive in and however often.
With noise-free simulated sensors the truth never gives one cell two states, so ``max``
never has to settle a real conflict; heights of one surface agree from every observer.

The module also holds the coverage of both layers (``coverage.floor``, ``.elevated`` and
``.total`` of summary.json): pure counting, so the coordinator can use it without the
simulator.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Final, TypeVar

import numpy as np
import numpy.typing as npt

from gridmap.errors import MapError, MapMismatchError
from protocol.grid import FREE, OCCUPIED, GridGeometry
from protocol.grid import UNKNOWN as _UNKNOWN

__all__ = [
    "NO_SURFACE",
    "SURFACE",
    "UNKNOWN",
    "Coverage",
    "ElevatedCoverage",
    "ElevatedMap",
    "ElevatedObservation",
    "layered_coverage",
]

_T = TypeVar("_T", bound=np.generic)

#: Not seen from above.
UNKNOWN: Final = _UNKNOWN
#: Seen from above: no elevated surface there (floor, or a wall).
NO_SURFACE: Final = FREE
#: An elevated surface, mapped by a down-facing sensor.
SURFACE: Final = OCCUPIED


def _sorted_unique(name: str, idx: npt.NDArray[np.int64], size: int) -> None:
    if idx.ndim != 1 or idx.dtype != np.int64:
        raise MapError(f"{name} must be a 1-D int64 array, got {idx.ndim}-D {idx.dtype}")
    if idx.size == 0:
        return
    if idx.size > 1 and not bool(np.all(idx[1:] > idx[:-1])):
        raise MapError(f"{name} must be strictly increasing (sorted, no duplicates)")
    if int(idx[0]) < 0 or int(idx[-1]) >= size:
        raise MapError(f"{name} holds a cell off the grid of {size} cells")


def _check_values(
    states: npt.NDArray[np.int8], heights: npt.NDArray[np.float32], *, allow_unknown: bool
) -> None:
    if states.dtype != np.int8:
        raise MapError(f"states must have dtype int8, got {states.dtype}")
    if heights.dtype != np.float32:
        raise MapError(f"heights_m must have dtype float32, got {heights.dtype}")
    if states.shape != heights.shape:
        raise MapError(f"states {states.shape} and heights_m {heights.shape} differ in shape")
    ok = (states == NO_SURFACE) | (states == SURFACE)
    if allow_unknown:
        ok |= states == UNKNOWN
    if not bool(ok.all()):
        allowed = "-1, 0 or 100" if allow_unknown else "0 or 100"
        raise MapError(f"states must be {allowed}, got {int(states[~ok].flat[0])}")
    surface = states == SURFACE
    if not bool(np.all(np.isfinite(heights))):
        raise MapError("heights_m must be finite")
    if bool(np.any(heights[surface] <= 0)):
        raise MapError("a SURFACE cell needs a height > 0 m (height 0 is the floor)")
    if bool(np.any(heights[~surface] != 0)):
        raise MapError("heights_m must be 0 where the state is not SURFACE")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ElevatedObservation:
    """What one MAV reading saw, as flat cell indices of the grid.

    ``indices`` (strictly increasing) with ``states`` (NO_SURFACE or SURFACE) and
    ``heights_m`` (> 0 where SURFACE, else 0): a down-facing depth sensor's footprint.
    ``detected`` (strictly increasing): cells a horizontal sonar found elevated.
    """

    geometry: GridGeometry
    indices: npt.NDArray[np.int64]
    states: npt.NDArray[np.int8]
    heights_m: npt.NDArray[np.float32]
    detected: npt.NDArray[np.int64]

    def __post_init__(self) -> None:
        size = self.geometry.size
        _sorted_unique("indices", self.indices, size)
        _sorted_unique("detected", self.detected, size)
        if self.states.shape != self.indices.shape:
            raise MapError(
                f"states {self.states.shape} and indices {self.indices.shape} differ in shape"
            )
        _check_values(self.states, self.heights_m, allow_unknown=False)

    @classmethod
    def empty(cls, geometry: GridGeometry) -> ElevatedObservation:
        """An observation of nothing."""
        none = np.empty(0, dtype=np.int64)
        return cls(
            geometry=geometry,
            indices=none,
            states=np.empty(0, dtype=np.int8),
            heights_m=np.empty(0, dtype=np.float32),
            detected=none,
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ElevatedObservation):
            return NotImplemented
        return (
            self.geometry == other.geometry
            and np.array_equal(self.indices, other.indices)
            and np.array_equal(self.states, other.states)
            and np.array_equal(self.heights_m, other.heights_m)
            and np.array_equal(self.detected, other.detected)
        )

    __hash__ = None  # type: ignore[assignment]  # holds arrays: not hashable


class ElevatedMap:
    """The elevated layer's belief, joined from observations and other maps (see module doc)."""

    def __init__(self, geometry: GridGeometry) -> None:
        """An all-unknown map on ``geometry``."""
        self.geometry = geometry
        shape = (geometry.height, geometry.width)
        self._states = np.full(shape, UNKNOWN, dtype=np.int8)
        self._heights = np.zeros(shape, dtype=np.float32)
        self._detected = np.zeros(shape, dtype=bool)

    @classmethod
    def from_arrays(
        cls,
        geometry: GridGeometry,
        *,
        states: npt.NDArray[np.int8],
        heights_m: npt.NDArray[np.float32],
        detected: npt.NDArray[np.bool_],
    ) -> ElevatedMap:
        """A map holding copies of ``(height, width)`` arrays.

        Raises:
            MapError: wrong shape or dtype, a state other than -1/0/100, a height that is
                not finite, not > 0 on a SURFACE cell or not 0 elsewhere.
        """
        shape = (geometry.height, geometry.width)
        for name, array in (("states", states), ("heights_m", heights_m), ("detected", detected)):
            if array.shape != shape:
                raise MapError(f"{name} shape {array.shape} does not match the grid {shape}")
        if detected.dtype != np.bool_:
            raise MapError(f"detected must have dtype bool, got {detected.dtype}")
        _check_values(states, heights_m, allow_unknown=True)
        result = cls(geometry)
        result._states[...] = states
        result._heights[...] = heights_m
        result._detected[...] = detected
        return result

    @property
    def states(self) -> npt.NDArray[np.int8]:
        """A read-only ``[iy, ix]`` view of the states (UNKNOWN, NO_SURFACE, SURFACE)."""
        return _read_only(self._states)

    @property
    def heights_m(self) -> npt.NDArray[np.float32]:
        """A read-only ``[iy, ix]`` view of the mapped heights (0 where not SURFACE)."""
        return _read_only(self._heights)

    @property
    def detected(self) -> npt.NDArray[np.bool_]:
        """A read-only ``[iy, ix]`` view of the cells a sonar found elevated."""
        return _read_only(self._detected)

    @property
    def detected_unmapped(self) -> npt.NDArray[np.bool_]:
        """Cells a sonar found elevated that no down-facing sensor has mapped yet."""
        result: npt.NDArray[np.bool_] = self._detected & (self._states != SURFACE)
        return result

    @property
    def mapped_count(self) -> int:
        """Number of SURFACE cells."""
        return int(np.count_nonzero(self._states == SURFACE))

    def apply(self, observation: ElevatedObservation) -> int:
        """Join one observation in; return how many cells changed (state, height or flag).

        Raises:
            MapMismatchError: the observation is for another grid.
        """
        self._check_geometry(observation.geometry)
        states, heights = self._states.reshape(-1), self._heights.reshape(-1)
        detected = self._detected.reshape(-1)
        idx = observation.indices
        new_states = np.maximum(states[idx], observation.states)
        new_heights = np.maximum(heights[idx], observation.heights_m)
        changed = int(np.count_nonzero((new_states != states[idx]) | (new_heights != heights[idx])))
        states[idx] = new_states
        heights[idx] = new_heights
        flagged = observation.detected
        changed += int(np.count_nonzero(~detected[flagged]))
        detected[flagged] = True
        return changed

    def join(self, other: ElevatedMap) -> None:
        """Join another map of the same grid into this one, cell by cell.

        Raises:
            MapMismatchError: the other map is on another grid.
        """
        self._check_geometry(other.geometry)
        np.maximum(self._states, other._states, out=self._states)
        np.maximum(self._heights, other._heights, out=self._heights)
        np.logical_or(self._detected, other._detected, out=self._detected)

    def joined(self, other: ElevatedMap) -> ElevatedMap:
        """A new map: the join of this one and ``other`` (neither is changed)."""
        result = self.copy()
        result.join(other)
        return result

    def copy(self) -> ElevatedMap:
        """An independent copy."""
        return ElevatedMap.from_arrays(
            self.geometry, states=self._states, heights_m=self._heights, detected=self._detected
        )

    def _check_geometry(self, geometry: GridGeometry) -> None:
        if geometry != self.geometry:
            raise MapMismatchError(
                f"elevated grid {geometry} does not match this map's grid {self.geometry}"
            )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ElevatedMap):
            return NotImplemented
        return (
            self.geometry == other.geometry
            and np.array_equal(self._states, other._states)
            and np.array_equal(self._heights, other._heights)
            and np.array_equal(self._detected, other._detected)
        )

    __hash__ = None  # type: ignore[assignment]  # mutable


def _read_only(array: npt.NDArray[_T]) -> npt.NDArray[_T]:
    view = array.view()
    view.flags.writeable = False
    return view


@dataclass(frozen=True, slots=True, kw_only=True)
class Coverage:
    """Covered fractions in [0, 1] of the floor area F, the elevated area A and F ∪ A."""

    floor: float
    elevated: float
    total: float

    def to_dict(self) -> Mapping[str, float]:
        """``{"floor": ..., "elevated": ..., "total": ...}`` as summary.json reports them."""
        return {"floor": self.floor, "elevated": self.elevated, "total": self.total}


def layered_coverage(
    *, floor_known: int, floor_total: int, elevated_known: int, elevated_total: int
) -> Coverage:
    """Coverage of each layer and of both: ``total`` counts cells of F and A alike.

    F and A are disjoint (§III-A), so the total is (known F + known A) / (|F| + |A|). A layer
    with nothing to cover counts as fully covered (nothing is left to explore there: a world
    without desks has elevated coverage 1 and total coverage equal to the floor's).

    Raises:
        MapError: a count is negative or known exceeds its total.
    """
    for known, total, name in (
        (floor_known, floor_total, "floor"),
        (elevated_known, elevated_total, "elevated"),
    ):
        if not 0 <= known <= total:
            raise MapError(f"{name}: need 0 <= known ({known}) <= total ({total})")
    both = floor_total + elevated_total
    return Coverage(
        floor=floor_known / floor_total if floor_total else 1.0,
        elevated=elevated_known / elevated_total if elevated_total else 1.0,
        total=(floor_known + elevated_known) / both if both else 1.0,
    )


class ElevatedCoverage:
    """Mapped elevated surface / elevated surface to map (a truth mask of cells of A)."""

    def __init__(self, truth_surface: npt.NDArray[np.bool_]) -> None:
        """Keep the mask of the surface cells that count (for instance, reachable by air)."""
        if truth_surface.dtype != np.bool_ or truth_surface.ndim != 2:
            raise MapError(
                f"truth_surface must be a 2-D bool array, got {truth_surface.ndim}-D "
                f"{truth_surface.dtype}"
            )
        self.truth = truth_surface.copy()
        self.total = int(self.truth.sum())

    def known(self, states: npt.NDArray[np.int8]) -> int:
        """Surface cells of the truth that ``states`` holds as SURFACE."""
        if states.shape != self.truth.shape:
            raise MapMismatchError(f"states {states.shape} do not match {self.truth.shape}")
        return int(np.count_nonzero((states == SURFACE) & self.truth))

    def of(self, states: npt.NDArray[np.int8]) -> float:
        """The covered fraction in [0, 1] (1 when there is nothing to map)."""
        return self.known(states) / self.total if self.total else 1.0
