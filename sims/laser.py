"""A simulated planar laser range finder casting rays through a ground-truth grid.

Each ray walks the cells it crosses in order (Amanatides & Woo, "A Fast Voxel Traversal
Algorithm for Ray Tracing", Eurographics 1987, §3). The walk is vectorised over rays and
crossings instead of stepped: along a ray the crossings of vertical grid lines happen at
``t = tMaxX + k·tDeltaX`` and those of horizontal lines at ``t = tMaxY + m·tDeltaY``; the cell
entered at a vertical crossing has column ``ix0 + stepX·(k+1)`` and row ``iy0 + stepY·n`` where
``n`` counts the horizontal crossings not after it (and symmetrically). The first crossing into
a non-free cell ends the ray; crossings before it are the cells the ray passed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gridmap.occupancy import OccupancyMap
from protocol.grid import FREE, OCCUPIED, UNKNOWN
from sims.errors import SensorError

__all__ = ["LaserConfig", "LaserScanner"]

_TWO_PI = 2.0 * math.pi
# Direction components below this are treated as parallel to the grid lines.
_MIN_COMPONENT = 1e-12
_NO_VALUE = np.int8(-2)


@dataclass(frozen=True, slots=True, kw_only=True)
class LaserConfig:
    """Range, angular step and field of view (centred on the heading) of the laser."""

    range_m: float = 8.0
    angular_resolution_rad: float = math.radians(1.0)
    fov_rad: float = _TWO_PI

    def __post_init__(self) -> None:
        if not (math.isfinite(self.range_m) and self.range_m > 0):
            raise SensorError(f"range_m must be a finite number > 0, got {self.range_m}")
        if not (math.isfinite(self.fov_rad) and 0 < self.fov_rad <= _TWO_PI + 1e-12):
            raise SensorError(f"fov_rad must be in (0, 2π], got {self.fov_rad}")
        res = self.angular_resolution_rad
        if not (math.isfinite(res) and 0 < res <= self.fov_rad):
            raise SensorError(
                f"angular_resolution_rad must be in (0, fov_rad={self.fov_rad}], got {res}"
            )

    @property
    def full_circle(self) -> bool:
        """Whether the field of view is a whole turn (no duplicated end ray)."""
        return self.fov_rad >= _TWO_PI - 1e-9

    def ray_offsets_rad(self) -> npt.NDArray[np.float64]:
        """Ray angles relative to the heading, evenly spaced about angular_resolution_rad."""
        if self.full_circle:
            n = max(1, round(_TWO_PI / self.angular_resolution_rad))
            return -math.pi + np.arange(n, dtype=np.float64) * (_TWO_PI / n)
        n = max(1, round(self.fov_rad / self.angular_resolution_rad))
        half = self.fov_rad / 2.0
        return np.linspace(-half, half, n + 1, dtype=np.float64)


class LaserScanner:
    """Casts the rays of a LaserConfig through a ground-truth OccupancyMap."""

    def __init__(self, config: LaserConfig) -> None:
        """Keep the configuration and precompute the ray offsets."""
        self.config = config
        self._offsets = config.ray_offsets_rad()
        self._cache: tuple[OccupancyMap, npt.NDArray[np.int8], int] | None = None

    def scan(
        self, truth: OccupancyMap, x_m: float, y_m: float, yaw_rad: float
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int8]]:
        """Cells observed from a pose: passed cells FREE, the cell that stops a ray OCCUPIED.

        A ray stops at its range, at the grid edge, or at the first cell that is not free in
        ``truth``; an occupied stopping cell is reported, an unknown one (outside the
        building) is not.

        Returns:
            Flat cell indices (int64, strictly increasing) and their values (int8).

        Raises:
            SensorError: a non-finite pose or a sensor position off the grid.
        """
        if not (math.isfinite(x_m) and math.isfinite(y_m) and math.isfinite(yaw_rad)):
            raise SensorError(f"laser pose must be finite, got ({x_m}, {y_m}, {yaw_rad})")
        geo = truth.geometry
        gx = (x_m - geo.origin_x_m) / geo.resolution_m
        gy = (y_m - geo.origin_y_m) / geo.resolution_m
        ix0, iy0 = math.floor(gx), math.floor(gy)
        if not geo.contains(ix0, iy0):
            raise SensorError(
                f"laser at ({x_m}, {y_m}) m is off the map grid ({geo.width} x {geo.height} "
                f"cells from ({geo.origin_x_m}, {geo.origin_y_m}))"
            )
        start_value = int(truth.cells[iy0, ix0])
        if start_value != FREE:
            # Inside a wall every ray is blocked at once; in unknown space nothing is seen.
            if start_value == OCCUPIED:
                return (
                    np.array([geo.flat_index(ix0, iy0)], dtype=np.int64),
                    np.array([OCCUPIED], dtype=np.int8),
                )
            return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int8)

        range_cells = self.config.range_m / geo.resolution_m
        padded, pad = self._padded(truth, range_cells)
        padded_width = geo.width + 2 * pad
        part = _cast(
            padded=padded,
            padded_width=padded_width,
            base=(iy0 + pad) * padded_width + ix0 + pad,
            gx=gx,
            gy=gy,
            angles=yaw_rad + self._offsets,
            range_cells=range_cells,
        )

        # Gather into a window around the sensor so the result comes out sorted and unique.
        reach = math.ceil(range_cells) + 2
        side = 2 * reach + 1
        window = np.full(side * side, _NO_VALUE, dtype=np.int8)
        window[reach * side + reach] = FREE
        window[(part.free_oy + reach) * side + part.free_ox + reach] = FREE
        window[(part.hit_oy + reach) * side + part.hit_ox + reach] = OCCUPIED
        local = np.flatnonzero(window != _NO_VALUE)
        ix = ix0 - reach + local % side
        iy = iy0 - reach + local // side
        return (iy * geo.width + ix).astype(np.int64), window[local]

    def _padded(self, truth: OccupancyMap, range_cells: float) -> tuple[npt.NDArray[np.int8], int]:
        """The truth grid, flattened, with an UNKNOWN margin wider than the laser range."""
        if self._cache is None or self._cache[0] is not truth:
            pad = math.ceil(range_cells) + 3
            grid = np.pad(truth.cells, pad, constant_values=UNKNOWN).ravel()
            self._cache = (truth, grid, pad)
        return self._cache[1], self._cache[2]


@dataclass(frozen=True, slots=True)
class _Cast:
    """Cells seen by a set of rays, as offsets from the sensor cell."""

    free_ox: npt.NDArray[np.int64]
    free_oy: npt.NDArray[np.int64]
    hit_ox: npt.NDArray[np.int64]
    hit_oy: npt.NDArray[np.int64]


def _cast(
    *,
    padded: npt.NDArray[np.int8],
    padded_width: int,
    base: int,
    gx: float,
    gy: float,
    angles: npt.NDArray[np.float64],
    range_cells: float,
) -> _Cast:
    """Walk every ray from grid point (gx, gy) up to range_cells or its first non-free cell.

    ``padded`` is the flattened truth grid with an UNKNOWN margin wider than the range, and
    ``base`` the flat index of the sensor cell in it.
    """
    ix0, iy0 = math.floor(gx), math.floor(gy)
    n_k = math.ceil(range_cells) + 1
    k = np.arange(n_k, dtype=np.float64)
    t_x, step_x, t0_x, dt_x = _crossings(gx, ix0, np.cos(angles), k)
    t_y, step_y, t0_y, dt_y = _crossings(gy, iy0, np.sin(angles), k)
    # Row of each vertical crossing: horizontal crossings at or before it (ties step y
    # first); column of each horizontal crossing: vertical crossings strictly before it.
    kk = np.arange(1, n_k + 1, dtype=np.int64)[None, :]
    ox_x = step_x[:, None] * kk
    oy_x = step_y[:, None] * _count_before(t_x, t0_y, dt_y, n_k, inclusive=True)
    ox_y = step_x[:, None] * _count_before(t_y, t0_x, dt_x, n_k, inclusive=False)
    oy_y = step_y[:, None] * kk
    value_x = padded[base + oy_x * padded_width + ox_x]
    value_y = padded[base + oy_y * padded_width + ox_y]
    in_range_x = t_x <= range_cells
    in_range_y = t_y <= range_cells
    block_x = in_range_x & (value_x != FREE)
    block_y = in_range_y & (value_y != FREE)
    tb_x = np.where(block_x, t_x, np.inf)
    tb_y = np.where(block_y, t_y, np.inf)
    arg_x = np.argmin(tb_x, axis=1)
    arg_y = np.argmin(tb_y, axis=1)
    rows = np.arange(len(angles))
    first_x = tb_x[rows, arg_x]
    first_y = tb_y[rows, arg_y]
    y_blocks = first_y <= first_x
    t_block = np.minimum(first_x, first_y)[:, None]

    seen_x = in_range_x & (t_x < t_block)
    # At a tie the horizontal crossing comes first, so it is seen if an x-crossing blocks.
    seen_y = (in_range_y & ~block_y) & ((t_y < t_block) | ((t_y == t_block) & ~y_blocks[:, None]))
    hit_ox = np.where(y_blocks, ox_y[rows, arg_y], ox_x[rows, arg_x])
    hit_oy = np.where(y_blocks, oy_y[rows, arg_y], oy_x[rows, arg_x])
    hit_value = np.where(y_blocks, value_y[rows, arg_y], value_x[rows, arg_x])
    hit = np.isfinite(t_block[:, 0]) & (hit_value == OCCUPIED)
    return _Cast(
        free_ox=np.concatenate([ox_x[seen_x], ox_y[seen_y]]),
        free_oy=np.concatenate([oy_x[seen_x], oy_y[seen_y]]),
        hit_ox=hit_ox[hit],
        hit_oy=hit_oy[hit],
    )


def _crossings(
    g: float, i0: int, d: npt.NDArray[np.float64], k: npt.NDArray[np.float64]
) -> tuple[
    npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.float64]
]:
    """Distances (cells) of the k-th grid-line crossings along one axis, per ray."""
    step = np.where(d < 0, -1, 1).astype(np.int64)
    mag = np.maximum(np.abs(d), _MIN_COMPONENT)
    to_line = np.where(d < 0, g - i0, i0 + 1 - g)
    t0 = to_line / mag
    dt = 1.0 / mag
    return t0[:, None] + k[None, :] * dt[:, None], step, t0, dt


def _count_before(
    t: npt.NDArray[np.float64],
    t0: npt.NDArray[np.float64],
    dt: npt.NDArray[np.float64],
    limit: int,
    *,
    inclusive: bool,
) -> npt.NDArray[np.int64]:
    """How many crossings ``t0 + m·dt`` (per ray) come before each distance in ``t``.

    Clipped to ``limit``: counts past it belong to crossings beyond the range, and the clip
    keeps every looked-up cell inside the padded grid.
    """
    ratio = (t - t0[:, None]) / dt[:, None]
    count = np.floor(ratio) + 1.0 if inclusive else np.ceil(ratio)
    return np.clip(count, 0.0, float(limit)).astype(np.int64)
