"""Where MAVs should go, from the fused floor and elevated layers (Dewan et al. 2013 §III-B).

* the *air map* a MAV flies on, and the cells that block a UGV's view of a MAV (Eq. 7);
* MAV frontiers: passive (a detected region nobody maps) and active (the contour of a blob
  being mapped);
* pockets: enclosed unknown regions of the floor map, i.e. desks as a laser sees them;
* watch places: where a UGV can stand to see a MAV at its goal.

Pure functions of grids; :mod:`coordinator.team_planning` puts them into one iteration.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from coordinator.allocation import Goal
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from protocol.messages import DETECTED

__all__ = [
    "POCKET_ID",
    "SURFACE",
    "air_map",
    "mav_frontier_goals",
    "not_near",
    "pocket_goals",
    "pocket_sizes",
    "unmapped_surface",
    "walls",
    "watch_goals",
]

SURFACE = 100
#: Frontier ids of pocket goals start here (:func:`pocket_goals`); their utility is the
#: pocket's size, since none of its cells is a known surface yet.
POCKET_ID = 2_000_000


def air_map(floor: npt.NDArray[np.int8], elevated: npt.NDArray[np.int8]) -> npt.NDArray[np.int8]:
    """The map a MAV flies on: the floor map with every elevated cell (>= DETECTED) free, and
    the cells next to a mapped surface that nobody has seen, from above or from the floor (a
    desk's interior: the lasers stop at its edges); walls a laser saw stay walls."""
    grid, ground = np.asarray(elevated), np.asarray(floor)
    air = np.array(ground, dtype=np.int8, copy=True)
    near_surface = ndimage.binary_dilation(grid == SURFACE, structure=np.ones((3, 3), dtype=bool))
    air[(grid >= DETECTED) | ((grid == UNKNOWN) & (ground == UNKNOWN) & near_surface)] = FREE
    return air


def walls(floor: npt.NDArray[np.int8], elevated: npt.NDArray[np.int8]) -> npt.NDArray[np.bool_]:
    """Cells that block a UGV's sight of a MAV: occupied or unknown on the floor, unless an
    elevated surface (a MAV flies above desks). Unknown blocks because it may hide a wall:
    a watcher the program counts on must really see the MAV."""
    blocked: npt.NDArray[np.bool_] = (np.asarray(floor) != FREE) & (np.asarray(elevated) < DETECTED)
    return blocked


def unmapped_surface(
    floor: npt.NDArray[np.int8], elevated: npt.NDArray[np.int8]
) -> npt.NDArray[np.bool_]:
    """Cells that are, or may be, surface still to map from above: DETECTED cells, and cells
    unknown from above that the floor does not show free (a desk's interior: the UGVs'
    lasers stop at its edges) next to a mapped surface cell."""
    grid, ground = np.asarray(elevated), np.asarray(floor)
    eight = np.ones((3, 3), dtype=bool)
    hidden = (grid == UNKNOWN) & (ground != FREE)
    near_surface = ndimage.binary_dilation(grid == SURFACE, structure=eight)
    result: npt.NDArray[np.bool_] = (grid == DETECTED) | (hidden & near_surface)
    return result


def mav_frontier_goals(
    elevated: npt.NDArray[np.int8],
    geometry: GridGeometry,
    *,
    floor: npt.NDArray[np.int8] | None = None,
    spacing_m: float,
    max_goals: int,
    first_id: int = 0,
) -> list[Goal]:
    """Goals on the MAV frontiers of the elevated layer (Dewan et al. 2013 §III-B).

    * Passive MAV frontiers: 8-connected groups of DETECTED cells touching no mapped surface
      (a region the sonar found that nobody has mapped); goals on the group's cells.
    * Active MAV frontiers: the contour of a blob being mapped: mapped surface cells next
      to :func:`unmapped_surface` cells, and DETECTED cells touching a mapped surface; goals
      on those cells (surface cells, so a MAV can hover there; its footprint reaches in).

    Each group's cells are binned into squares of ``spacing_m`` and each bin's goal is its
    cell nearest the bin's mean. Goals of the largest groups come first; at most
    ``max_goals`` are kept. Without ``floor`` only DETECTED cells count as unmapped.
    """
    grid = np.asarray(elevated)
    eight = np.ones((3, 3), dtype=bool)
    ground = np.full(grid.shape, FREE, dtype=np.int8) if floor is None else np.asarray(floor)
    surface = grid == SURFACE
    todo = unmapped_surface(ground, grid)
    detected = grid == DETECTED
    touching = ndimage.binary_dilation(surface, structure=eight)
    contour = surface & ndimage.binary_dilation(todo, structure=eight)
    groups, _ = ndimage.label(detected, structure=eight)
    being_mapped = np.isin(groups, np.unique(groups[detected & touching])) & detected
    passive_cells = detected & ~being_mapped
    active_cells = contour | being_mapped
    goals: list[Goal] = []
    stride = max(1, round(spacing_m / geometry.resolution_m))
    for cells, kind in ((active_cells, "mav_active"), (passive_cells, "mav_passive")):
        if not cells.any():
            continue
        labels, count = ndimage.label(cells, structure=eight)
        iy, ix = np.nonzero(cells)
        lab = labels[iy, ix]
        order = np.argsort(-np.bincount(lab, minlength=count + 1)[1:], kind="stable") + 1
        for group in order.tolist():
            mask = lab == group
            gx, gy = ix[mask], iy[mask]
            bins = (gy // stride) * (geometry.width // stride + 1) + gx // stride
            for b in np.unique(bins).tolist():
                sel = bins == b
                bx, by = gx[sel], gy[sel]
                k = int(np.argmin((bx - bx.mean()) ** 2 + (by - by.mean()) ** 2))
                cell = (int(bx[k]), int(by[k]))
                goals.append(
                    Goal(
                        frontier_id=first_id + group + (0 if kind == "mav_active" else 500_000),
                        cell=cell,
                        xy_m=geometry.cell_to_world(*cell),
                        kind=kind,
                    )
                )
                if len(goals) >= max_goals:
                    return goals
    return goals


def pocket_goals(
    floor: npt.NDArray[np.int8],
    elevated: npt.NDArray[np.int8],
    geometry: GridGeometry,
    *,
    max_area_m2: float,
) -> list[Goal]:
    """Passive MAV goals at enclosed pockets of the floor map: connected unknown cells, not
    seen from above, walled in (no free floor cell next to them), off the map's border and at
    most ``max_area_m2`` large (largest first). A desk looks exactly like this to a UGV's
    laser: an occupied outline around an inside it cannot see. Dewan et al. 2013 leave the
    detection of elevated regions to the MAVs' sonar (§III-B); without pockets, a desk that
    only a UGV without a MAV passed was never mapped (seen in runs). A pillar's pocket goes
    too: the depth sensor then sees no surface there."""
    ground, grid = np.asarray(floor), np.asarray(elevated)
    hidden = (ground == UNKNOWN) & (grid == UNKNOWN)
    if not hidden.any():
        return []
    eight = np.ones((3, 3), dtype=bool)
    labels, count = ndimage.label(hidden, structure=eight)
    max_cells = max_area_m2 / geometry.resolution_m**2
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    border = set(
        np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])).tolist()
    )
    # A pocket next to a free floor cell is an unexplored area, not a desk's inside.
    near_free = ndimage.grey_dilation(labels, footprint=eight)[ground == FREE]
    open_to_floor = set(np.unique(near_free).tolist())
    goals: list[Goal] = []
    for group in (np.argsort(-sizes[1:], kind="stable") + 1).tolist():
        if sizes[group] > max_cells or group in border or group in open_to_floor:
            continue
        iy, ix = np.nonzero(labels == group)
        k = int(np.argmin((ix - ix.mean()) ** 2 + (iy - iy.mean()) ** 2))
        cell = (int(ix[k]), int(iy[k]))
        goals.append(
            Goal(
                frontier_id=POCKET_ID + group,
                cell=cell,
                xy_m=geometry.cell_to_world(*cell),
                kind="mav_passive",
            )
        )
    return goals


def pocket_sizes(floor: npt.NDArray[np.int8], elevated: npt.NDArray[np.int8]) -> dict[int, int]:
    """Cells of each hidden pocket by its goals' frontier id (see :func:`pocket_goals`)."""
    hidden = (np.asarray(floor) == UNKNOWN) & (np.asarray(elevated) == UNKNOWN)
    labels, count = ndimage.label(hidden, structure=np.ones((3, 3), dtype=bool))
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    return {POCKET_ID + g: int(sizes[g]) for g in range(1, count + 1)}


def not_near(
    goals: list[Goal], points: Sequence[tuple[float, float]], radius_m: float
) -> list[Goal]:
    """The goals farther than ``radius_m`` from every point (a MAV's blacklist)."""
    if not points or not goals:
        return goals
    pts = np.asarray(points, dtype=np.float64)
    return [
        g
        for g in goals
        if bool((np.hypot(pts[:, 0] - g.xy_m[0], pts[:, 1] - g.xy_m[1]) > radius_m).all())
    ]


_WATCH_REACH_M = 2.5


def watch_goals(
    floor: npt.NDArray[np.int8], geometry: GridGeometry, mav_goals: Sequence[Goal], radius_m: float
) -> list[Goal]:
    """For each MAV goal, places a UGV can stand to see a MAV there: in each of the four
    quadrants around it, the known-free floor cell nearest to it with the UGV's clearance
    (within :data:`_WATCH_REACH_M`). Several directions, because a desk or a wall may hide the
    goal from one side (the program picks a place that does see it, Eq. 7). One goal per
    distinct cell."""
    grid = np.asarray(floor)
    res = geometry.resolution_m
    reach = max(1, math.ceil(_WATCH_REACH_M / res))
    pad = math.ceil(radius_m / res) + 1
    seen: set[tuple[int, int]] = set()
    out: list[Goal] = []
    for goal in mav_goals:
        gx, gy = goal.cell
        x0, x1 = max(0, gx - reach - pad), min(geometry.width, gx + reach + pad + 1)
        y0, y1 = max(0, gy - reach - pad), min(geometry.height, gy + reach + pad + 1)
        window = grid[y0:y1, x0:x1]
        occupied = window == OCCUPIED
        clearance = (
            ndimage.distance_transform_edt(~occupied, sampling=res)
            if occupied.any()
            else np.full(window.shape, np.inf)
        )
        ys, xs = np.nonzero((window == FREE) & (clearance > radius_m))
        dx, dy = xs + x0 - gx, ys + y0 - gy
        d2 = dx * dx + dy * dy
        for quadrant in (
            (dx >= 0) & (dy > 0),
            (dx > 0) & (dy <= 0),
            (dx <= 0) & (dy < 0),
            (dx < 0) & (dy >= 0),
        ):
            near = np.flatnonzero(quadrant & (d2 <= reach * reach))
            if near.size == 0:
                continue
            k = int(near[np.argmin(d2[near])])
            cell = (int(xs[k] + x0), int(ys[k] + y0))
            if cell in seen:
                continue
            seen.add(cell)
            xy_m = geometry.cell_to_world(*cell)
            out.append(Goal(frontier_id=goal.frontier_id, cell=cell, xy_m=xy_m))
    return out
