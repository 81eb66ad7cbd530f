"""Frontiers: free cells bordering unknown space, grouped, with reachable goal cells.

A frontier cell is a FREE cell with an UNKNOWN 4-neighbour (Yamauchi, "A Frontier-Based
Approach for Autonomous Exploration", CIRA 1997, §2; the exploration paper's §III uses the
same definition). Frontier cells are grouped by 8-connectivity. Each group gets candidate
goal cells about ``goal_spacing_m`` apart, snapped onto cells the robot can stand on.

:func:`find_frontiers` computes everything from one map. :class:`FrontierTracker` gives the
same frontiers for a changing map while recomputing only the windows around changed cells:
the frontier mask and the nearest-passable field (at frontier cells) are kept between
versions, and the frontier cells are grouped as a sparse graph of the frontier cells alone.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.sparse import coo_array
from scipy.sparse.csgraph import connected_components

from coordinator.errors import FrontierError
from gridmap.traversability import cover
from protocol.grid import FREE, UNKNOWN, GridGeometry

__all__ = ["Frontier", "FrontierTracker", "cluster_cells", "find_frontiers", "frontier_mask"]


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
    expected = (geometry.height, geometry.width)
    if cells.shape != expected or passable.shape != expected:
        raise FrontierError(
            f"cells {cells.shape} and passable {passable.shape} must match geometry {expected}"
        )
    if passable.dtype != np.bool_:
        raise FrontierError(f"passable must be a bool array, got {passable.dtype}")
    _check_parameters(min_size_cells, goal_spacing_m, snap_radius_m)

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

    return _frontiers(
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


def _frontiers(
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


def _check_parameters(min_size_cells: int, goal_spacing_m: float, snap_radius_m: float) -> None:
    if min_size_cells < 1:
        raise FrontierError(f"min_size_cells must be >= 1, got {min_size_cells}")
    if not (math.isfinite(goal_spacing_m) and goal_spacing_m > 0):
        raise FrontierError(f"goal_spacing_m must be a finite number > 0, got {goal_spacing_m}")
    if not (math.isfinite(snap_radius_m) and snap_radius_m >= 0):
        raise FrontierError(f"snap_radius_m must be a finite number >= 0, got {snap_radius_m}")


def cluster_cells(flat: npt.NDArray[np.int64], width: int) -> list[npt.NDArray[np.int64]]:
    """8-connected groups of the cells ``flat`` (increasing flat indices on a grid of
    ``width`` columns), each increasing, ordered by their first cell.

    The groups of ``ndimage.label`` with a 3 x 3 structure, from a graph of the given cells
    only (no pass over the whole grid).
    """
    n = flat.size
    if n == 0:
        return []
    ix = flat % width
    rows: list[npt.NDArray[np.int64]] = []
    cols: list[npt.NDArray[np.int64]] = []
    for step, dx in ((1, 1), (width - 1, -1), (width, 0), (width + 1, 1)):
        wanted = flat + step
        pos = np.minimum(np.searchsorted(flat, wanted), n - 1)
        ok = (flat[pos] == wanted) & (ix + dx >= 0) & (ix + dx < width)
        rows.append(np.flatnonzero(ok))
        cols.append(pos[ok])
    src, dst = np.concatenate(rows), np.concatenate(cols)
    graph = coo_array((np.ones(src.size, dtype=np.int8), (src, dst)), shape=(n, n))
    count, labels = connected_components(graph, directed=False)
    order = np.argsort(labels, kind="stable")  # each group stays in increasing flat order
    bounds = np.searchsorted(labels[order], np.arange(count + 1))
    groups = [flat[order[bounds[i] : bounds[i + 1]]] for i in range(count)]
    groups.sort(key=lambda m: int(m[0]))
    return groups


def _renumbered(frontier: Frontier, new_id: int) -> Frontier:
    """``frontier`` with another id, sharing its (read-only) cell array."""
    result: Frontier = object.__new__(Frontier)
    for name in ("cells", "centroid_xy", "goals"):
        object.__setattr__(result, name, getattr(frontier, name))
    object.__setattr__(result, "id", new_id)
    return result


#: Side (cells) of the tiles in which the nearest-passable field is recomputed.
_SNAP_TILE = 16
_SNAP_FILL = 0.25

#: Offset marking "no passable cell within the snap reach".
_FAR = np.iinfo(np.int16).max


class FrontierTracker:
    """:func:`find_frontiers` for a changing map, recomputing around changed cells.

    The frontier mask and the nearest-passable field (distance and cell) are kept between
    map versions; :meth:`update` recomputes them in the windows it is given.
    """

    def __init__(
        self,
        geometry: GridGeometry,
        *,
        min_size_cells: int = 3,
        goal_spacing_m: float = 1.0,
        snap_radius_m: float = 0.5,
    ) -> None:
        """Start from an all-unknown map (no frontier).

        Raises:
            FrontierError: a parameter is out of range.
        """
        _check_parameters(min_size_cells, goal_spacing_m, snap_radius_m)
        self.geometry = geometry
        self.min_size_cells = min_size_cells
        self.goal_spacing_m = goal_spacing_m
        self.snap_radius_m = snap_radius_m
        shape = (geometry.height, geometry.width)
        self.mask = np.zeros(shape, dtype=bool)
        #: Offset (rows, columns) of the nearest passable cell, _FAR beyond the snap reach:
        #: 4 bytes a cell instead of a distance and two indices.
        self._offset = np.full((2, *shape), _FAR, dtype=np.int16)
        #: Last frontiers by first flat cell, and the groups that gave no frontier.
        self._previous: dict[int, Frontier] = {}
        self._dropped: dict[int, npt.NDArray[np.int64]] = {}
        #: Cells beyond which a passable cell cannot be a snap target.
        self._snap_cells = math.ceil(snap_radius_m / geometry.resolution_m) + 1

    def update(
        self,
        cells: npt.NDArray[np.int8],
        passable: npt.NDArray[np.bool_],
        windows: list[tuple[slice, slice]],
    ) -> list[Frontier]:
        """Frontiers of ``cells``, where only the ``windows`` changed since the last call.

        A window must hold every cell whose value or passability changed, grown by one cell.

        Raises:
            FrontierError: shapes disagree with the geometry.
        """
        expected = (self.geometry.height, self.geometry.width)
        if cells.shape != expected or passable.shape != expected:
            raise FrontierError(
                f"cells {cells.shape} and passable {passable.shape} must match geometry {expected}"
            )
        height, width = expected
        res, m = self.geometry.resolution_m, self._snap_cells
        tile = _SNAP_TILE
        need = np.zeros((-(-height // tile), -(-width // tile)), dtype=bool)
        for rows, cols in windows:
            r0, r1 = max(rows.start - 1, 0), min(rows.stop + 1, height)
            c0, c1 = max(cols.start - 1, 0), min(cols.stop + 1, width)
            fresh = frontier_mask(cells[r0:r1, c0:c1])
            # The window's own border lacks outside neighbours: keep only its inside.
            self.mask[rows, cols] = fresh[
                rows.start - r0 : rows.stop - r0, cols.start - c0 : cols.stop - c0
            ]
        for rows, cols in windows:
            # Frontier cells whose nearest passable cell may have changed: within the snap
            # reach of the window. Only frontier cells ever read the field.
            s0, s1 = max(rows.start - m, 0), min(rows.stop + m, height)
            t0, t1 = max(cols.start - m, 0), min(cols.stop + m, width)
            fy, fx = np.nonzero(self.mask[s0:s1, t0:t1])
            need[(fy + s0) // tile, (fx + t0) // tile] = True
        # Loose rectangles: each costs a distance transform call (fewer, larger ones win).
        need = ndimage.binary_dilation(need, structure=np.ones((3, 3), dtype=bool))
        for b0, b1, a0, a1 in cover(np.asarray(need, dtype=bool), fill=_SNAP_FILL):
            s0, s1 = b0 * tile, min(b1 * tile, height)
            t0, t1 = a0 * tile, min(a1 * tile, width)
            q0, q1 = max(s0 - m, 0), min(s1 + m, height)
            p0, p1 = max(t0 - m, 0), min(t1 + m, width)
            near = passable[q0:q1, p0:p1]
            if near.any():
                index = ndimage.distance_transform_edt(
                    ~near, sampling=res, return_distances=False, return_indices=True
                )
                rows_at = np.arange(s0, s1)[:, None]
                cols_at = np.arange(t0, t1)[None, :]
                dy = index[0, s0 - q0 : s1 - q0, t0 - p0 : t1 - p0] + q0 - rows_at
                dx = index[1, s0 - q0 : s1 - q0, t0 - p0 : t1 - p0] + p0 - cols_at
                far = (np.abs(dy) > m) | (np.abs(dx) > m)
                self._offset[0, s0:s1, t0:t1] = np.where(far, _FAR, dy)
                self._offset[1, s0:s1, t0:t1] = np.where(far, _FAR, dx)
            else:
                self._offset[:, s0:s1, t0:t1] = _FAR
        groups = cluster_cells(np.flatnonzero(self.mask), width)
        # A group with the same cells as before and no window near it keeps its goals.
        touched = np.zeros(expected, dtype=bool)
        for rows, cols in windows:
            touched[
                max(rows.start - m, 0) : rows.stop + m, max(cols.start - m, 0) : cols.stop + m
            ] = True
        changed_groups: list[npt.NDArray[np.int64]] = []
        kept: dict[int, Frontier] = {}
        dropped: dict[int, npt.NDArray[np.int64]] = {}
        if groups:  # whether a change came near each group, for all groups at once
            sizes = np.array([g.size for g in groups])
            near_change = np.logical_or.reduceat(
                touched.flat[np.concatenate(groups)], np.cumsum(sizes) - sizes
            )
        for members, near in zip(groups, near_change.tolist() if groups else [], strict=True):
            first = int(members[0])
            old = self._previous.get(first)
            old_cells = (
                old.cells[:, 1] * width + old.cells[:, 0]
                if old is not None
                else self._dropped.get(first)
            )
            if (
                old_cells is not None
                and old_cells.size == members.size
                and not near
                and np.array_equal(old_cells, members)
            ):
                if old is not None:
                    kept[first] = old
                else:
                    dropped[first] = members  # still too small or out of the robot's reach
            else:
                changed_groups.append(members)
        found = {
            int(f.cells[0, 1]) * width + int(f.cells[0, 0]): f
            for f in _frontiers(
                changed_groups,
                self.geometry,
                snap=self._snap,
                min_size_cells=self.min_size_cells,
                goal_spacing_m=self.goal_spacing_m,
                snap_radius_m=self.snap_radius_m,
            )
        }
        for members in changed_groups:
            if int(members[0]) not in found:
                dropped[int(members[0])] = members
        found.update(kept)
        frontiers = [
            found[first] if found[first].id == i else _renumbered(found[first], i)
            for i, first in enumerate(sorted(found))
        ]
        self._previous = {int(f.cells[0, 1]) * width + int(f.cells[0, 0]): f for f in frontiers}
        self._dropped = dropped
        return frontiers

    def _snap(
        self, iy: npt.NDArray[np.int64], ix: npt.NDArray[np.int64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """Nearest passable cells of frontier cells, measured as find_frontiers measures them
        (the distance transform's own formula, so the snap radius cuts at the same cells)."""
        dy = self._offset[0, iy, ix].astype(np.int64)
        dx = self._offset[1, iy, ix].astype(np.int64)
        res = self.geometry.resolution_m
        distance = np.sqrt((dy.astype(np.float64) * res) ** 2 + (dx.astype(np.float64) * res) ** 2)
        distance[dy == _FAR] = np.inf
        return distance, iy + dy, ix + dx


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
    goals: list[tuple[int, int]] = []
    pick = 0
    while True:
        goal = (int(near_x[pick]), int(near_y[pick]))
        if goal not in goals:
            goals.append(goal)
        gap = np.minimum(gap, res * np.hypot(ix - ix[pick], iy - iy[pick]))
        far = np.flatnonzero(gap >= spacing_m)
        if far.size == 0:
            return tuple(goals)
        pick = int(far[0])
