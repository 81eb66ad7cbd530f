"""The laser's vectorised walk of every crossing up to the range, as the last release scanned:
the oracle that the compiled walk must match cell for cell and bit for bit.

Kept as it was, so that a change to :mod:`sims.ray_walk` is checked against the semantics
the simulations were recorded with (ties, the clip of the crossing counts, unknown cells).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from gridmap.occupancy import OccupancyMap
from protocol.grid import FREE, OCCUPIED, UNKNOWN
from sims.laser import LaserConfig

_MIN_COMPONENT = 1e-12
_NO_VALUE = np.int8(-2)


class ReferenceScanner:
    """LaserScanner.scan as it was before the compiled walk (the padded grid cached alike)."""

    def __init__(self, config: LaserConfig) -> None:
        """Keep the configuration; the first scan of a map pads it."""
        self.config = config
        self._cache: tuple[OccupancyMap, npt.NDArray[np.int8]] | None = None

    def scan(
        self, truth: OccupancyMap, x_m: float, y_m: float, yaw_rad: float
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int8]]:
        """The cells seen from a finite pose on the grid (no validation)."""
        geo = truth.geometry
        gx = (x_m - geo.origin_x_m) / geo.resolution_m
        gy = (y_m - geo.origin_y_m) / geo.resolution_m
        ix0, iy0 = math.floor(gx), math.floor(gy)
        start_value = int(truth.cells[iy0, ix0])
        if start_value != FREE:
            if start_value == OCCUPIED:
                return (
                    np.array([geo.flat_index(ix0, iy0)], dtype=np.int64),
                    np.array([OCCUPIED], dtype=np.int8),
                )
            return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int8)
        range_cells = self.config.range_m / geo.resolution_m
        pad = math.ceil(range_cells) + 3
        if self._cache is None or self._cache[0] is not truth:
            self._cache = (truth, np.pad(truth.cells, pad, constant_values=UNKNOWN).ravel())
        padded_width = geo.width + 2 * pad
        free_ox, free_oy, hit_ox, hit_oy = _cast(
            padded=self._cache[1],
            padded_width=padded_width,
            base=(iy0 + pad) * padded_width + ix0 + pad,
            gx=gx,
            gy=gy,
            angles=yaw_rad + self.config.ray_offsets_rad(),
            range_cells=range_cells,
        )
        reach = math.ceil(range_cells) + 2
        side = 2 * reach + 1
        window = np.full(side * side, _NO_VALUE, dtype=np.int8)
        window[reach * side + reach] = FREE
        window[(free_oy + reach) * side + free_ox + reach] = FREE
        window[(hit_oy + reach) * side + hit_ox + reach] = OCCUPIED
        local = np.flatnonzero(window != _NO_VALUE)
        ix = ix0 - reach + local % side
        iy = iy0 - reach + local // side
        return (iy * geo.width + ix).astype(np.int64), window[local]


def reference_scan(
    truth: OccupancyMap, config: LaserConfig, x_m: float, y_m: float, yaw_rad: float
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int8]]:
    """One scan of a fresh :class:`ReferenceScanner`."""
    return ReferenceScanner(config).scan(truth, x_m, y_m, yaw_rad)


def _cast(
    *,
    padded: npt.NDArray[np.int8],
    padded_width: int,
    base: int,
    gx: float,
    gy: float,
    angles: npt.NDArray[np.float64],
    range_cells: float,
) -> tuple[npt.NDArray[np.int64], ...]:
    """Every crossing of every ray up to the full range; the cells before the first block."""
    ix0, iy0 = math.floor(gx), math.floor(gy)
    n_k = math.ceil(range_cells) + 1
    k = np.arange(n_k, dtype=np.float64)
    t_x, step_x, t0_x, dt_x = _crossings(gx, ix0, np.cos(angles), k)
    t_y, step_y, t0_y, dt_y = _crossings(gy, iy0, np.sin(angles), k)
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
    seen_y = (in_range_y & ~block_y) & ((t_y < t_block) | ((t_y == t_block) & ~y_blocks[:, None]))
    hit_ox = np.where(y_blocks, ox_y[rows, arg_y], ox_x[rows, arg_x])
    hit_oy = np.where(y_blocks, oy_y[rows, arg_y], oy_x[rows, arg_x])
    hit_value = np.where(y_blocks, value_y[rows, arg_y], value_x[rows, arg_x])
    hit = np.isfinite(t_block[:, 0]) & (hit_value == OCCUPIED)
    return (
        np.concatenate([ox_x[seen_x], ox_y[seen_y]]),
        np.concatenate([oy_x[seen_x], oy_y[seen_y]]),
        hit_ox[hit],
        hit_oy[hit],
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
    """How many crossings ``t0 + m·dt`` (per ray) come before each distance in ``t``."""
    ratio = (t - t0[:, None]) / dt[:, None]
    count = np.floor(ratio) + 1.0 if inclusive else np.ceil(ratio)
    return np.clip(count, 0.0, float(limit)).astype(np.int64)
