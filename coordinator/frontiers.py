"""Frontiers: free cells bordering unknown space, grouped, with reachable goal cells.

A frontier cell is a FREE cell with an UNKNOWN 4-neighbour (Yamauchi, "A Frontier-Based
Approach for Autonomous Exploration", CIRA 1997, §2; the exploration paper's §III uses the
same definition). Frontier cells are grouped by 8-connectivity. Each group gets candidate
goal cells about ``goal_spacing_m`` apart, snapped onto cells the robot can stand on.

:func:`find_frontiers` computes everything from one map; :func:`frontiers_of_groups` turns
groups of frontier cells into :class:`Frontier` objects (centroid and goals), for it and for
:class:`~coordinator.frontier_tracker.FrontierTracker`, which gives the same frontiers for a
changing map.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from coordinator.errors import FrontierError
from protocol.grid import FREE, UNKNOWN, GridGeometry

__all__ = [
    "Frontier",
    "Snap",
    "check_frontier_parameters",
    "check_map_shapes",
    "find_frontiers",
    "frontier_mask",
    "frontiers_of_groups",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class Frontier:
    """One connected frontier.

    Attributes:
        id: position in the list returned by :func:`find_frontiers` (0..k-1).
        cells: ``(n, 2)`` int64 ``(ix, iy)`` frontier cells in increasing flat index.
        centroid_xy: mean of the cell centres, metres in the grid frame.
        goals: candidate goal cells ``(ix, iy)``, each passable for the robot.
    """

    id: int
    cells: npt.NDArray[np.int64]
    centroid_xy: tuple[float, float]
    goals: tuple[tuple[int, int], ...]

    def __post_init__(self) -> None:
        if self.id < 0:
            raise FrontierError(f"frontier id must be >= 0, got {self.id}")
        cells = np.array(self.cells, dtype=np.int64, copy=True)
        if cells.ndim != 2 or cells.shape[1] != 2 or cells.shape[0] == 0:
            raise FrontierError(
                f"frontier cells must be a non-empty (n, 2) array, got {cells.shape}"
            )
        if not self.goals:
            raise FrontierError("a frontier needs at least one goal cell")
        cells.flags.writeable = False
        object.__setattr__(self, "cells", cells)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Frontier):
            return NotImplemented
        return (
            self.id == other.id
            and self.centroid_xy == other.centroid_xy
            and self.goals == other.goals
            and np.array_equal(self.cells, other.cells)
        )

    def __hash__(self) -> int:
        return hash((self.id, self.centroid_xy, self.goals, self.cells.tobytes()))

    @property
    def size(self) -> int:
        """Number of frontier cells."""
        return int(self.cells.shape[0])


def frontier_mask(cells: npt.NDArray[np.int8]) -> npt.NDArray[np.bool_]:
    """FREE cells with at least one UNKNOWN 4-neighbour (the grid edge is not unknown)."""
    unknown = cells == UNKNOWN
    near = np.zeros_like(unknown)
    near[1:, :] |= unknown[:-1, :]
    near[:-1, :] |= unknown[1:, :]
    near[:, 1:] |= unknown[:, :-1]
    near[:, :-1] |= unknown[:, 1:]
    result: npt.NDArray[np.bool_] = (cells == FREE) & near
    return result


def find_frontiers(
    cells: npt.NDArray[np.int8],
    geometry: GridGeometry,
    passable: npt.NDArray[np.bool_],
    *,
    min_size_cells: int = 3,
    goal_spacing_m: float = 1.0,
    snap_radius_m: float = 0.5,
) -> list[Frontier]:
    """Frontiers of a map, ordered by their lowest flat cell index, ids 0..k-1.

    Args:
        cells: ``(height, width)`` int8 occupancy grid.
        geometry: its geometry.
        passable: cells the robot may stand on (see ``planning.traversable``).
        min_size_cells: smaller frontiers are dropped.
        goal_spacing_m: goals are sampled about this far apart along a frontier.
        snap_radius_m: a frontier cell yields a goal at the nearest passable cell if that
            lies within this distance; frontiers without any goal are dropped (unreachable
            for this robot size).

    Raises:
        FrontierError: shapes disagree or a parameter is out of range.
    """
    cells = np.asarray(cells)
    passable = np.asarray(passable)
    check_map_shapes(cells, passable, geometry)
    if passable.dtype != np.bool_:
        raise FrontierError(f"passable must be a bool array, got {passable.dtype}")
    check_frontier_parameters(min_size_cells, goal_spacing_m, snap_radius_m)

    labels, count = ndimage.label(frontier_mask(cells), structure=np.ones((3, 3), dtype=bool))
    if count == 0 or not passable.any():
        return []
    res = geometry.resolution_m
    # Nearest passable cell to every cell, and how far it is (metres).
    snap_distance, nearest = ndimage.distance_transform_edt(
        ~passable, sampling=res, return_indices=True
    )
    flat_labels = labels.ravel()
    order = np.flatnonzero(flat_labels)  # increasing flat index
    # Group cell indices per label, each in increasing flat index.
    by_label = order[np.argsort(flat_labels[order], kind="stable")]
    bounds = np.searchsorted(flat_labels[by_label], np.arange(1, count + 2))
    members_list = [by_label[bounds[i] : bounds[i + 1]] for i in range(count)]
    members_list.sort(key=lambda m: int(m[0]))

    def snap(
        iy: npt.NDArray[np.int64], ix: npt.NDArray[np.int64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        return snap_distance[iy, ix], nearest[0, iy, ix], nearest[1, iy, ix]

    return frontiers_of_groups(
        members_list,
        geometry,
        snap=snap,
        min_size_cells=min_size_cells,
        goal_spacing_m=goal_spacing_m,
        snap_radius_m=snap_radius_m,
    )


#: For frontier cells ``(iy, ix)``: distance (m) to the nearest passable cell, and its row
#: and column.
Snap = Callable[
    [npt.NDArray[np.int64], npt.NDArray[np.int64]],
    tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.int64]],
]


def frontiers_of_groups(
    members_list: list[npt.NDArray[np.int64]],
    geometry: GridGeometry,
    *,
    snap: Snap,
    min_size_cells: int,
    goal_spacing_m: float,
    snap_radius_m: float,
) -> list[Frontier]:
    """Frontiers from groups of flat cell indices (each increasing), in the given order."""
    res = geometry.resolution_m
    frontiers: list[Frontier] = []
    big = [m for m in members_list if m.size >= min_size_cells]
    if not big:
        return frontiers
    # One snap lookup for the cells of every frontier, then cut per frontier.
    every = np.concatenate(big)
    all_iy, all_ix = np.divmod(every, geometry.width)
    distance, near_y, near_x = snap(all_iy, all_ix)
    sizes = np.array([m.size for m in big])
    starts = np.cumsum(sizes) - sizes
    # Centroids for all at once (integer sums, so equal to each frontier's mean).
    mean_x = np.add.reduceat(all_ix, starts) / sizes
    mean_y = np.add.reduceat(all_iy, starts) / sizes
    # A frontier narrower than the goal spacing gets one goal: its first snappable cell's
    # (what the greedy sampling gives, without a loop per frontier).
    wide = np.maximum.reduceat(all_ix, starts) - np.minimum.reduceat(all_ix, starts)
    tall = np.maximum.reduceat(all_iy, starts) - np.minimum.reduceat(all_iy, starts)
    small = res * np.hypot(wide, tall) < goal_spacing_m - 1e-9
    snappable = distance <= snap_radius_m
    index = np.arange(every.size)
    first_ok = np.minimum.reduceat(np.where(snappable, index, every.size), starts)
    for g, members in enumerate(big):
        start, stop = int(starts[g]), int(starts[g]) + members.size
        if small[g]:
            pick = int(first_ok[g])
            if pick >= stop:
                continue
            goals: tuple[tuple[int, int], ...] = ((int(near_x[pick]), int(near_y[pick])),)
        else:
            goals = _goals(
                all_ix[start:stop],
                all_iy[start:stop],
                snap=(distance[start:stop], near_y[start:stop], near_x[start:stop]),
                res=res,
                spacing_m=goal_spacing_m,
                snap_radius_m=snap_radius_m,
            )
            if not goals:
                continue
        centroid = (
            geometry.origin_x_m + (float(mean_x[g]) + 0.5) * res,
            geometry.origin_y_m + (float(mean_y[g]) + 0.5) * res,
        )
        frontiers.append(
            Frontier(
                id=len(frontiers),
                cells=np.column_stack([all_ix[start:stop], all_iy[start:stop]]),
                centroid_xy=centroid,
                goals=goals,
            )
        )
    return frontiers


def check_map_shapes(
    cells: npt.NDArray[np.int8], passable: npt.NDArray[np.bool_], geometry: GridGeometry
) -> None:
    """Raise :class:`FrontierError` unless both grids have the geometry's shape."""
    expected = (geometry.height, geometry.width)
    if cells.shape != expected or passable.shape != expected:
        raise FrontierError(
            f"cells {cells.shape} and passable {passable.shape} must match geometry {expected}"
        )


def check_frontier_parameters(
    min_size_cells: int, goal_spacing_m: float, snap_radius_m: float
) -> None:
    """Raise :class:`FrontierError` when a frontier parameter is out of range."""
    if min_size_cells < 1:
        raise FrontierError(f"min_size_cells must be >= 1, got {min_size_cells}")
    if not (math.isfinite(goal_spacing_m) and goal_spacing_m > 0):
        raise FrontierError(f"goal_spacing_m must be a finite number > 0, got {goal_spacing_m}")
    if not (math.isfinite(snap_radius_m) and snap_radius_m >= 0):
        raise FrontierError(f"snap_radius_m must be a finite number >= 0, got {snap_radius_m}")


def _goals(
    ix: npt.NDArray[np.int64],
    iy: npt.NDArray[np.int64],
    *,
    snap: tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.int64]],
    res: float,
    spacing_m: float,
    snap_radius_m: float,
) -> tuple[tuple[int, int], ...]:
    """Greedy samples at least ``spacing_m`` apart among the snappable frontier cells.

    Cells are visited in flat-index order; a cell is sampled when it is at least the spacing
    from every earlier sample, so every snappable cell ends up within the spacing of one.
    """
    snap_distance, near_y, near_x = snap
    snappable = snap_distance <= snap_radius_m
    ix, iy = ix[snappable], iy[snappable]
    near_y, near_x = near_y[snappable], near_x[snappable]
    if ix.size == 0:
        return ()
    gap = np.full(ix.size, np.inf)
    goals: dict[tuple[int, int], None] = {}  # insertion-ordered, without repeats
    pick = 0
    while True:
        goals.setdefault((int(near_x[pick]), int(near_y[pick])))
        # Cells up to the pick were passed over for good (a gap only shrinks): the next
        # sample is the first later cell still at least the spacing from every sample.
        rest = slice(pick + 1, None)
        gap[rest] = np.minimum(gap[rest], res * np.hypot(ix[rest] - ix[pick], iy[rest] - iy[pick]))
        far = np.flatnonzero(gap[rest] >= spacing_m)
        if far.size == 0:
            return tuple(goals)
        pick += 1 + int(far[0])
