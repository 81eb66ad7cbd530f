"""Furnishing any map: tables and desks of seeded sizes and heights placed in its free space.

Issue 10: ``--furnish N`` makes any ROS map usable for UGV+MAV runs. Each piece is an
axis-aligned rectangle (an :class:`~sims.elevated_world.ElevatedRegion`) lying wholly on
free floor of the main free area, apart from the others by a gap, and placed only if the
UGVs' space stays connected: the cells a UGV of the given radius can stand on (inflated free
floor, :func:`gridmap.traversability.inflate`) that were in the largest connected part before
the furniture must all remain one 8-connected part after it (checked with
:func:`gridmap.occupancy.reachable_free`). So no corridor or door is closed, and every
surface is reachable by air (it lies in the main free area, and MAVs fly over furniture).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from gridmap.occupancy import OccupancyMap, reachable_free
from gridmap.traversability import inflate
from protocol.grid import FREE, OCCUPIED
from sims.elevated_world import ElevatedRegion, rasterise
from sims.errors import SimError

__all__ = ["FurnishConfig", "FurnishError", "furnish"]

_EIGHT = np.ones((3, 3), dtype=bool)


class FurnishError(SimError):
    """Furniture parameters are invalid, or the map has no room for the pieces asked for."""


@dataclass(frozen=True, slots=True, kw_only=True)
class FurnishConfig:
    """Ranges ``(low, high)`` the pieces are drawn from, and the placement rules.

    The defaults span coffee tables to counters: 0.6-1.8 m by 0.5-1.0 m, 0.45-1.1 m high
    (a choice: the paper names "desks, tables" (§III-A) without sizes).
    """

    length_m: tuple[float, float] = (0.6, 1.8)
    width_m: tuple[float, float] = (0.5, 1.0)
    height_m: tuple[float, float] = (0.45, 1.1)
    ugv_radius_m: float = 0.2
    gap_m: float = 0.3
    attempts_per_piece: int = 200

    def __post_init__(self) -> None:
        for name in ("length_m", "width_m", "height_m"):
            low, high = getattr(self, name)
            if not (math.isfinite(low) and math.isfinite(high) and 0 < low <= high):
                raise FurnishError(f"{name} must be a range 0 < low <= high, got {(low, high)}")
        for name in ("ugv_radius_m", "gap_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise FurnishError(f"{name} must be a finite number >= 0, got {value}")
        if self.attempts_per_piece < 1:
            raise FurnishError(f"attempts_per_piece must be >= 1, got {self.attempts_per_piece}")


def furnish(
    floor: OccupancyMap,
    n: int,
    rng: np.random.Generator,
    *,
    config: FurnishConfig | None = None,
    existing: Sequence[ElevatedRegion] = (),
) -> tuple[ElevatedRegion, ...]:
    """Place ``n`` pieces on ``floor`` (after ``existing`` ones, which they avoid).

    Every random choice comes from ``rng``: the same seed gives the same pieces.

    Returns:
        The new regions, named ``desk<k>`` (k counting on from the existing regions).

    Raises:
        FurnishError: ``n`` < 0, bad parameters, or not all pieces fit after
            ``n * attempts_per_piece`` tries.
    """
    cfg = config or FurnishConfig()
    if n < 0:
        raise FurnishError(f"n must be >= 0, got {n}")
    geo = floor.geometry
    res = geo.resolution_m
    free = np.asarray(floor.cells == FREE)
    taken = np.zeros_like(free)
    for region in existing:
        taken |= rasterise(region.polygon, geo, label=f"region {region.name!r}") & free
    main_air = _largest(free)
    keep = _largest(_ugv_passable(floor, taken, cfg.ugv_radius_m))
    gap_cells = math.ceil(cfg.gap_m / res)
    candidates = np.argwhere(main_air & ~taken)  # (iy, ix)
    near = _grow(taken, gap_cells)
    placed: list[ElevatedRegion] = []
    attempts = 0
    while len(placed) < n:
        if attempts >= n * cfg.attempts_per_piece or candidates.shape[0] == 0:
            raise FurnishError(
                f"placed {len(placed)} of {n} pieces in {attempts} attempts: the map has too "
                "little open floor for them (ask for fewer or smaller pieces, or a smaller gap)"
            )
        attempts += 1
        piece = _draw(rng, candidates, floor, cfg, f"desk{len(existing) + len(placed) + 1}")
        if piece is None:
            continue
        mask = rasterise(piece.polygon, geo)
        if not mask.any() or not bool(np.all(main_air[mask])):
            continue
        if bool(np.any(near[mask])):
            continue
        if not _still_connected(floor, taken | mask, keep, cfg.ugv_radius_m):
            continue
        taken |= mask
        near = _grow(taken, gap_cells)
        placed.append(piece)
    return tuple(placed)


def _draw(
    rng: np.random.Generator,
    candidates: npt.NDArray[np.int64],
    floor: OccupancyMap,
    cfg: FurnishConfig,
    name: str,
) -> ElevatedRegion | None:
    """One random piece centred on a random candidate cell (None if it leaves the map)."""
    geo = floor.geometry
    length = round(float(rng.uniform(*cfg.length_m)), 2)
    width = round(float(rng.uniform(*cfg.width_m)), 2)
    height = round(float(rng.uniform(*cfg.height_m)), 2)
    if rng.random() < 0.5:
        length, width = width, length
    iy, ix = (int(v) for v in candidates[rng.integers(candidates.shape[0])])
    cx, cy = geo.cell_to_world(ix, iy)
    x0, x1 = round(cx - length / 2, 3), round(cx + length / 2, 3)
    y0, y1 = round(cy - width / 2, 3), round(cy + width / 2, 3)
    right = geo.origin_x_m + geo.width * geo.resolution_m
    top = geo.origin_y_m + geo.height * geo.resolution_m
    if x0 < geo.origin_x_m or y0 < geo.origin_y_m or x1 > right or y1 > top:
        return None
    polygon = ((x0, y0), (x1, y0), (x1, y1), (x0, y1))
    return ElevatedRegion(name=name, polygon=polygon, height_m=max(height, 0.01))


def _grow(mask: npt.NDArray[np.bool_], cells: int) -> npt.NDArray[np.bool_]:
    """``mask`` and the cells within ``cells`` 8-steps of it (the gap kept around pieces)."""
    if cells == 0 or not mask.any():
        return mask.copy()
    grown: npt.NDArray[np.bool_] = ndimage.binary_dilation(mask, structure=_EIGHT, iterations=cells)
    return grown


def _ugv_passable(
    floor: OccupancyMap, furniture: npt.NDArray[np.bool_], radius_m: float
) -> npt.NDArray[np.bool_]:
    cells = np.array(floor.cells)
    cells[furniture] = OCCUPIED
    return inflate(cells, floor.geometry.resolution_m, radius_m)


def _largest(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """The largest 8-connected part of ``mask`` (the lowest label among equals)."""
    labels, count = ndimage.label(mask, structure=_EIGHT)
    if count == 0:
        return np.zeros_like(mask)
    sizes = np.bincount(labels.ravel())[1:]
    result: npt.NDArray[np.bool_] = labels == int(np.argmax(sizes)) + 1
    return result


def _still_connected(
    floor: OccupancyMap,
    furniture: npt.NDArray[np.bool_],
    keep: npt.NDArray[np.bool_],
    radius_m: float,
) -> bool:
    """Whether the UGV-passable cells left of ``keep`` form one 8-connected part."""
    left = keep & _ugv_passable(floor, furniture, radius_m)
    seeds = np.argwhere(left)
    if seeds.shape[0] == 0:
        return False
    grid = np.where(left, FREE, OCCUPIED).astype(np.int8)
    reached = reachable_free(
        OccupancyMap(geometry=floor.geometry, cells=grid), [(int(seeds[0, 1]), int(seeds[0, 0]))]
    )
    return int(reached.sum()) == int(left.sum())
