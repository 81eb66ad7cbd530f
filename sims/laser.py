"""A simulated planar laser range finder casting rays through a ground-truth grid.

The rays are walked by :func:`sims.ray_walk.walk_rays` (compiled); the scanner checks the
pose, handles a sensor that is not in free space, and keeps each thread's window of marks.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gridmap.occupancy import OccupancyMap
from protocol.grid import FREE, OCCUPIED
from sims.errors import SensorError
from sims.ray_walk import walk_rays, window_shape

__all__ = ["LaserConfig", "LaserScanner"]

_TWO_PI = 2.0 * math.pi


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
    """Casts the rays of a LaserConfig through a ground-truth OccupancyMap.

    A scanner may be shared between threads: each thread walks in a window of its own, and
    the walk releases the GIL, so threads scan in parallel.
    """

    def __init__(self, config: LaserConfig) -> None:
        """Keep the configuration and precompute the ray offsets."""
        self.config = config
        self._offsets = config.ray_offsets_rad()
        self._local = threading.local()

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
        angles = yaw_rad + self._offsets
        return walk_rays(
            cells=np.ascontiguousarray(truth.cells),
            gx=gx,
            gy=gy,
            cos=np.cos(angles),
            sin=np.sin(angles),
            range_cells=range_cells,
            window=self._window(window_shape(range_cells)),
        )

    def _window(self, shape: tuple[int, int]) -> npt.NDArray[np.uint64]:
        """This thread's cleared window of marks, of the given shape."""
        window: npt.NDArray[np.uint64] | None = getattr(self._local, "window", None)
        if window is None or window.shape != shape:
            window = np.zeros(shape, dtype=np.uint64)
            self._local.window = window
        return window
