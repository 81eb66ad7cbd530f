"""A MAV's simulated sensors: a down-facing depth sensor and a horizontal sonar.

Dewan et al. 2013 §VI-A: "the MAV was simulated with a horizontal sonar and downward
pointing 3D sensor"; §III-B: elevated regions "are identified using sonar data in simulation
by tracing the path of the sonar through the occupancy grid map and its obstacles", and an
active MAV "starts mapping the regions below it using its down facing 3D sensor". The paper
gives no ranges or angles, so every number below is a parameter with a default we chose.

Both sensors read a :class:`~sims.elevated_world.SurfaceField`: per cell the top of what
stands there (0 floor, h a surface, inf a wall, NaN unknown). Their readings are
:class:`~gridmap.elevated.ElevatedObservation` s, which :meth:`ElevatedMap.apply
<gridmap.elevated.ElevatedMap.apply>` joins into the elevated map.

Geometry (lengths in metres, the MAV at ``(x, y)`` at altitude ``z``):

- Depth sensor, a cone of half-angle ``a = fov_rad / 2`` about the vertical. A cell whose
  centre is at horizontal distance ``r`` and whose top is at height ``h < z`` is in the
  footprint when ``r <= (z - h) tan a`` and its slant distance ``sqrt(r² + (z - h)²)`` is
  at most ``range_m`` (the footprint on a surface shrinks as the surface rises). It is seen
  when nothing on the straight segment from the sensor to the point ``(centre, h)`` rises
  above the segment: for each other cell the segment crosses, whose top is the segment's
  height where it leaves that cell (the segment descends, so that is its lowest point in
  the cell) or more, the view is blocked; walls and unknown space always block. A seen
  surface is reported SURFACE with its height, a seen floor cell NO_SURFACE; a wall cell in
  the floor-level footprint that is itself seen is reported NO_SURFACE (nothing to map
  there), so elevated frontiers never wait on walls; unknown cells are never reported.
- Sonar, a fan of horizontal rays at altitude ``z``, each a beam of vertical half-angle
  ``b``. A ray walks the cells it crosses (from the one after the MAV's): a wall or unknown
  cell ends it with nothing detected; a surface of top ``h`` whose cell the ray leaves at
  horizontal distance ``t`` is within the beam when ``h >= z - t tan b``: the echo detects
  it and ends the ray. Floor echoes are not obstacles (a sonar's floor return comes at a
  known range and is gated out). ``b = π/2`` (the default) detects every surface in line
  of sight within range, the paper's "tracing the path of the sonar through the grid".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gridmap.elevated import NO_SURFACE, SURFACE, ElevatedObservation
from protocol.grid import GridGeometry
from sims.elevated_world import SurfaceField
from sims.errors import SensorError

__all__ = [
    "DepthSensor",
    "DepthSensorConfig",
    "Sonar",
    "SonarConfig",
    "Traversal",
    "traverse",
]

_TWO_PI = 2.0 * math.pi
#: Pieces of a ray shorter than this (cells) are grid-corner touches, not crossings.
_EPS = 1e-9
_MIN_COMPONENT = 1e-12


@dataclass(frozen=True, slots=True, kw_only=True)
class DepthSensorConfig:
    """The down-facing depth sensor: full cone angle and slant range.

    Defaults: a 60° cone (footprint radius 0.58 m per metre above the surface) and 5 m.
    """

    fov_rad: float = math.radians(60.0)
    range_m: float = 5.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fov_rad) and 0 < self.fov_rad < math.pi):
            raise SensorError(f"fov_rad must be in (0, π), got {self.fov_rad}")
        if not (math.isfinite(self.range_m) and self.range_m > 0):
            raise SensorError(f"range_m must be a finite number > 0, got {self.range_m}")


@dataclass(frozen=True, slots=True, kw_only=True)
class SonarConfig:
    """The horizontal sonar: range, ray spacing, fan width and beam half-angle.

    Defaults: 4 m, a ray every 2°, all round, ``beam_half_angle_rad = π/2`` (see module doc).
    """

    range_m: float = 4.0
    angular_resolution_rad: float = math.radians(2.0)
    fov_rad: float = _TWO_PI
    beam_half_angle_rad: float = math.pi / 2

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
        b = self.beam_half_angle_rad
        if not (math.isfinite(b) and 0 <= b <= math.pi / 2):
            raise SensorError(f"beam_half_angle_rad must be in [0, π/2], got {b}")

    def ray_offsets_rad(self) -> npt.NDArray[np.float64]:
        """Ray angles relative to the heading."""
        if self.fov_rad >= _TWO_PI - 1e-9:
            n = max(1, round(_TWO_PI / self.angular_resolution_rad))
            return -math.pi + np.arange(n, dtype=np.float64) * (_TWO_PI / n)
        n = max(1, round(self.fov_rad / self.angular_resolution_rad))
        return np.linspace(-self.fov_rad / 2, self.fov_rad / 2, n + 1, dtype=np.float64)


@dataclass(frozen=True, slots=True)
class Traversal:
    """The cells segments cross, in order: arrays of shape (segments, pieces).

    ``ix``, ``iy`` the cell of each piece, ``t_in``/``t_out`` where the segment enters and
    leaves it (grid cells from the start), ``valid`` which pieces exist.
    """

    ix: npt.NDArray[np.int64]
    iy: npt.NDArray[np.int64]
    t_in: npt.NDArray[np.float64]
    t_out: npt.NDArray[np.float64]
    valid: npt.NDArray[np.bool_]


def traverse(
    gx: float,
    gy: float,
    dx: npt.NDArray[np.float64],
    dy: npt.NDArray[np.float64],
    length: npt.NDArray[np.float64],
) -> Traversal:
    """Cells crossed by segments from grid point ``(gx, gy)`` along unit ``(dx, dy)`` for
    ``length`` (all in cells), in order along each segment.

    The crossings of vertical grid lines (``t = (k - gx) / dx``) and horizontal ones are
    merged in sorted order per segment; each piece between consecutive crossings lies in
    one cell, found from its midpoint. Pieces shorter than 1e-9 cells (a segment through a
    grid corner) are dropped.
    """
    n = math.ceil(float(length.max(initial=0.0))) + 2
    k = np.arange(n, dtype=np.float64)
    parts = [np.zeros((dx.size, 1)), length[:, None]]
    for g, d in ((gx, dx), (gy, dy)):
        i0 = math.floor(g)
        mag = np.maximum(np.abs(d), _MIN_COMPONENT)
        first = np.where(d < 0, g - i0, i0 + 1 - g) / mag
        t = first[:, None] + k[None, :] / mag[:, None]
        parts.append(np.where(np.abs(d)[:, None] < _MIN_COMPONENT, np.inf, t))
    t_all = np.sort(np.minimum(np.concatenate(parts, axis=1), length[:, None]), axis=1)
    t_in, t_out = t_all[:, :-1], t_all[:, 1:]
    valid = (t_out - t_in) > _EPS
    mid = (t_in + t_out) / 2
    ix = np.floor(gx + mid * dx[:, None]).astype(np.int64)
    iy = np.floor(gy + mid * dy[:, None]).astype(np.int64)
    return Traversal(ix=ix, iy=iy, t_in=t_in, t_out=t_out, valid=valid)


def _grid_point(geometry: GridGeometry, x_m: float, y_m: float) -> tuple[float, float]:
    return (
        (x_m - geometry.origin_x_m) / geometry.resolution_m,
        (y_m - geometry.origin_y_m) / geometry.resolution_m,
    )


def _lookup(
    field: SurfaceField, ix: npt.NDArray[np.int64], iy: npt.NDArray[np.int64]
) -> npt.NDArray[np.float64]:
    """Tops at cells, NaN (unknown, opaque) off the grid."""
    geo = field.geometry
    on = (ix >= 0) & (ix < geo.width) & (iy >= 0) & (iy < geo.height)
    top = np.full(ix.shape, np.nan)
    top[on] = field.top_m[iy[on], ix[on]]
    return top


def _check_pose(field: SurfaceField, x_m: float, y_m: float, altitude_m: float) -> None:
    if not (math.isfinite(x_m) and math.isfinite(y_m) and math.isfinite(altitude_m)):
        raise SensorError(f"MAV pose must be finite, got ({x_m}, {y_m}) at {altitude_m} m")
    geo = field.geometry
    ix, iy = geo.world_to_cell(x_m, y_m)
    if not geo.contains(ix, iy):
        raise SensorError(f"MAV at ({x_m}, {y_m}) m is off the map grid")
    top = float(field.top_m[iy, ix])
    if not (math.isfinite(top) and altitude_m > top):
        raise SensorError(
            f"MAV at ({x_m}, {y_m}) m, {altitude_m} m up is not above its cell "
            f"(top {top} m: a wall, unknown space or a surface at least as high)"
        )


class DepthSensor:
    """The down-facing depth sensor (geometry in the module docstring)."""

    def __init__(self, config: DepthSensorConfig | None = None) -> None:
        self.config = config or DepthSensorConfig()
        self._tan = math.tan(self.config.fov_rad / 2)

    def footprint_radius_m(self, altitude_m: float, height_m: float = 0.0) -> float:
        """Radius of the footprint on a surface ``height_m`` high (0 if not below)."""
        drop = altitude_m - height_m
        if drop <= 0:
            return 0.0
        horizontal = drop * self._tan
        reach = self.config.range_m**2 - drop**2
        return min(horizontal, math.sqrt(reach)) if reach >= 0 else 0.0

    def observe(
        self, field: SurfaceField, x_m: float, y_m: float, altitude_m: float
    ) -> ElevatedObservation:
        """The cells seen below a MAV at ``(x_m, y_m)``, ``altitude_m`` above the floor.

        Raises:
            SensorError: a non-finite pose, off the grid, or not above its cell.
        """
        _check_pose(field, x_m, y_m, altitude_m)
        geo = field.geometry
        res = geo.resolution_m
        gx, gy = _grid_point(geo, x_m, y_m)
        reach = math.ceil(self.footprint_radius_m(altitude_m) / res) + 1
        cx0, cy0 = math.floor(gx), math.floor(gy)
        oy, ox = np.mgrid[-reach : reach + 1, -reach : reach + 1]
        ix = (cx0 + ox).ravel().astype(np.int64)
        iy = (cy0 + oy).ravel().astype(np.int64)
        top = _lookup(field, ix, iy)
        wall = np.isinf(top)
        surface_h = np.where(wall, 0.0, top)  # walls: the floor-level footprint
        r = np.hypot((ix + 0.5 - gx) * res, (iy + 0.5 - gy) * res)
        drop = altitude_m - surface_h
        inside = (
            np.isfinite(surface_h)
            & (drop > 0)
            & (r <= drop * self._tan + 1e-12)
            & (np.hypot(r, drop) <= self.config.range_m + 1e-12)
        )
        ix, iy, top, surface_h, drop = (
            ix[inside],
            iy[inside],
            top[inside],
            surface_h[inside],
            drop[inside],
        )
        seen = self._visible(field, gx=gx, gy=gy, altitude_m=altitude_m, ix=ix, iy=iy, drop=drop)
        ix, iy, top = ix[seen], iy[seen], top[seen]
        order = np.argsort(iy * geo.width + ix)
        ix, iy, top = ix[order], iy[order], top[order]
        is_surface = np.isfinite(top) & (top > 0)
        return ElevatedObservation(
            geometry=geo,
            indices=(iy * geo.width + ix).astype(np.int64),
            states=np.where(is_surface, SURFACE, NO_SURFACE).astype(np.int8),
            heights_m=np.where(is_surface, top, 0.0).astype(np.float32),
            detected=np.empty(0, dtype=np.int64),
        )

    def _visible(
        self,
        field: SurfaceField,
        *,
        gx: float,
        gy: float,
        altitude_m: float,
        ix: npt.NDArray[np.int64],
        iy: npt.NDArray[np.int64],
        drop: npt.NDArray[np.float64],
    ) -> npt.NDArray[np.bool_]:
        """Whether each target cell's centre point is seen (nothing rises above the view)."""
        vx, vy = ix + 0.5 - gx, iy + 0.5 - gy
        length = np.hypot(vx, vy)
        safe = np.where(length > 0, length, 1.0)
        walk = traverse(gx, gy, vx / safe, vy / safe, length)
        tops = _lookup(field, walk.ix, walk.iy)
        # The view's height where it leaves each crossed cell; the target's own cell is
        # where the view ends, so it does not block itself.
        height = altitude_m - drop[:, None] * (walk.t_out / safe[:, None])
        own = (walk.ix == ix[:, None]) & (walk.iy == iy[:, None])
        blocks = walk.valid & ~own & ~(tops < height)  # NaN (unknown) and inf block
        seen: npt.NDArray[np.bool_] = ~blocks.any(axis=1)
        return seen


class Sonar:
    """The horizontal sonar (geometry in the module docstring)."""

    def __init__(self, config: SonarConfig | None = None) -> None:
        self.config = config or SonarConfig()
        self._offsets = self.config.ray_offsets_rad()

    def scan(
        self, field: SurfaceField, x_m: float, y_m: float, yaw_rad: float, altitude_m: float
    ) -> ElevatedObservation:
        """The surface cells the sonar's echoes detect (``detected`` of the observation).

        Raises:
            SensorError: a non-finite pose, off the grid, or not above its cell.
        """
        if not math.isfinite(yaw_rad):
            raise SensorError(f"sonar yaw must be finite, got {yaw_rad}")
        _check_pose(field, x_m, y_m, altitude_m)
        geo = field.geometry
        res = geo.resolution_m
        gx, gy = _grid_point(geo, x_m, y_m)
        angles = yaw_rad + self._offsets
        length = np.full(angles.size, self.config.range_m / res)
        walk = traverse(gx, gy, np.cos(angles), np.sin(angles), length)
        tops = _lookup(field, walk.ix, walk.iy)
        start = (walk.ix == math.floor(gx)) & (walk.iy == math.floor(gy))
        tan_b = math.tan(self.config.beam_half_angle_rad)
        lowest = altitude_m - walk.t_out * res * tan_b  # the beam's lower edge, per cell
        surface = np.isfinite(tops) & (tops > 0) & (tops >= lowest)
        opaque = ~np.isfinite(tops)  # walls and unknown space
        stops = walk.valid & ~start & (surface | opaque)
        first = np.argmax(stops, axis=1)
        rows = np.arange(angles.size)
        hit = stops[rows, first] & surface[rows, first]
        cells = walk.iy[rows[hit], first[hit]] * geo.width + walk.ix[rows[hit], first[hit]]
        empty = ElevatedObservation.empty(geo)
        return ElevatedObservation(
            geometry=geo,
            indices=empty.indices,
            states=empty.states,
            heights_m=empty.heights_m,
            detected=np.unique(cells).astype(np.int64),
        )
