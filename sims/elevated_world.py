"""Worlds with an elevated layer: a ROS map_server map plus table tops and desks with heights.

A world file (YAML, docs/worlds.md; parsed by :mod:`sims.world_file`) names a map_server
map by a path relative to itself and lists elevated regions as polygons in the map frame with
a height; start poses are optional::

    map: office.yaml
    elevated:
      - {name: desk1, height_m: 0.75, polygon: [[1.0, 1.0], [2.2, 1.0], [2.2, 1.6], [1.0, 1.6]]}
    starts: {ugv: [[0.5, 0.5]], mav: [[0.5, 0.5]]}

Dewan et al. 2013 §III-A: UGVs explore the floor area F, MAVs the area A above obstacles such
as desks and tables, and A is disjoint from F. So a cell whose centre lies inside a region's
polygon (and is free floor in the map) is a surface of A: an obstacle for UGVs (it is
OCCUPIED in :meth:`ElevatedWorld.ugv_occupancy`) but free air for MAVs flying above it
(:meth:`ElevatedWorld.mav_occupancy`). Walls (occupied map cells) block everyone, and a
region's cells on walls or on unknown space stay walls or unknown.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from gridmap.elevated import NO_SURFACE, SURFACE, ElevatedMap
from gridmap.errors import MapError
from gridmap.occupancy import OccupancyMap, reachable_free
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from sims.errors import SimError

__all__ = [
    "ElevatedRegion",
    "ElevatedWorld",
    "StartPoses",
    "SurfaceField",
    "WorldError",
    "rasterise",
]


class WorldError(MapError, SimError):
    """A world file or an elevated region is missing or malformed (a MapError and a SimError)."""


Point = tuple[float, float]


@dataclass(frozen=True, slots=True, kw_only=True)
class ElevatedRegion:
    """One elevated surface: a simple polygon in the map frame (metres) at ``height_m``."""

    name: str
    polygon: tuple[Point, ...]
    height_m: float

    def __post_init__(self) -> None:
        if not self.name:
            raise WorldError("region name must be non-empty")
        label = f"region {self.name!r}"
        if not (isinstance(self.height_m, int | float) and math.isfinite(self.height_m)):
            raise WorldError(f"{label}: height_m must be a finite number, got {self.height_m!r}")
        if self.height_m <= 0:
            raise WorldError(
                f"{label}: height_m must be > 0 (a surface above the floor), got {self.height_m}"
            )
        polygon = self.polygon
        if len(polygon) < 3:
            raise WorldError(f"{label}: a polygon needs at least 3 vertices, got {len(polygon)}")
        for i, (x, y) in enumerate(polygon):
            if not (math.isfinite(x) and math.isfinite(y)):
                raise WorldError(f"{label}: vertex {i} ({x}, {y}) is not finite")
        _check_simple(polygon, label)

    @property
    def area_m2(self) -> float:
        """The polygon's area (shoelace formula)."""
        return abs(_signed_area(self.polygon))


@dataclass(frozen=True, slots=True, kw_only=True)
class StartPoses:
    """Optional start points ``(x_m, y_m)`` of each kind of vehicle, in the map frame."""

    ugv: tuple[Point, ...] = ()
    mav: tuple[Point, ...] = ()


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SurfaceField:
    """The 2.5-D truth a MAV's sensors see: the top of what stands in each cell.

    ``top_m[iy, ix]`` is 0 on floor, the height of an elevated surface, ``inf`` on a wall
    (walls reach the ceiling) and NaN on unknown space (outside the building: opaque, never
    reported).
    """

    geometry: GridGeometry
    top_m: npt.NDArray[np.float64]

    def __post_init__(self) -> None:
        shape = (self.geometry.height, self.geometry.width)
        if self.top_m.shape != shape or self.top_m.dtype != np.float64:
            raise WorldError(
                f"top_m must be a float64 array of shape {shape}, got "
                f"{self.top_m.dtype} {self.top_m.shape}"
            )
        if bool(np.any(self.top_m < 0)):
            raise WorldError("top_m must be >= 0 (or inf for walls, NaN for unknown)")
        frozen = self.top_m.copy()
        frozen.flags.writeable = False
        object.__setattr__(self, "top_m", frozen)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ElevatedWorld:
    """A floor map with its elevated regions rasterised onto the floor grid.

    Attributes:
        name: for messages and summaries.
        floor: the map_server map: walls OCCUPIED, floor FREE, outside UNKNOWN.
        regions: the elevated regions.
        starts: optional start points.
        heights_m: ``[iy, ix]`` height of the surface in each cell, 0 where there is none
            (computed; read-only).
        surface: ``[iy, ix]`` cells of the elevated area A (computed; read-only).

    Raises:
        WorldError: a region reaches outside the map, covers no free floor cell, or a start
            is not where its vehicle can stand.
    """

    name: str
    floor: OccupancyMap
    regions: tuple[ElevatedRegion, ...]
    starts: StartPoses = field(default_factory=StartPoses)
    heights_m: npt.NDArray[np.float32] = field(init=False)
    surface: npt.NDArray[np.bool_] = field(init=False)

    def __post_init__(self) -> None:
        geo = self.floor.geometry
        shape = (geo.height, geo.width)
        if not self.regions:
            # A world without regions (a plain map_server map) holds no per-cell layer: its
            # heights and surface are read-only zero-stride views of one value, not two
            # full grids (19 MB at 4 M cells, 5 bytes a cell, in every process that loads it).
            object.__setattr__(self, "heights_m", np.broadcast_to(np.float32(0.0), shape))
            object.__setattr__(self, "surface", np.broadcast_to(np.False_, shape))
            self._check_starts()
            return
        free = self.floor.cells == FREE
        heights = np.zeros(shape, dtype=np.float32)
        names: set[str] = set()
        for region in self.regions:
            if region.name in names:
                raise WorldError(f"{self.name}: two regions are named {region.name!r}")
            names.add(region.name)
            mask = rasterise(region.polygon, geo, label=f"{self.name}: region {region.name!r}")
            on_floor = mask & free
            if not on_floor.any():
                raise WorldError(
                    f"{self.name}: region {region.name!r} covers no free floor cell (its cell "
                    "centres lie on walls or unknown space, or it is thinner than a cell)"
                )
            # Overlapping regions: the taller surface is the one seen from above.
            heights[on_floor] = np.maximum(heights[on_floor], np.float32(region.height_m))
        heights.flags.writeable = False
        surface = heights > 0
        surface.flags.writeable = False
        object.__setattr__(self, "heights_m", heights)
        object.__setattr__(self, "surface", surface)
        self._check_starts()

    def _check_starts(self) -> None:
        """Raise WorldError unless every start is where its vehicle can stand."""
        # The UGVs' floor is a full-grid copy in a world with regions: built only if needed.
        ugv = self.ugv_occupancy() if self.starts.ugv else self.floor
        for x, y in self.starts.ugv:
            if not ugv.is_free(x, y):
                raise WorldError(f"{self.name}: UGV start ({x}, {y}) is not on free floor")
        for x, y in self.starts.mav:
            if not self.floor.is_free(x, y):
                raise WorldError(
                    f"{self.name}: MAV start ({x}, {y}) is not above free floor or a surface"
                )

    @property
    def geometry(self) -> GridGeometry:
        """The grid shared by the floor and the elevated layer."""
        return self.floor.geometry

    def ugv_occupancy(self) -> OccupancyMap:
        """The floor truth for UGVs (laser and planner): surfaces of A are OCCUPIED.

        Without regions this is :attr:`floor` itself (an immutable map, so sharing it is
        safe): a UGV process then holds one copy of the world's grid, not two.
        """
        if not self.regions:
            return self.floor
        cells = np.array(self.floor.cells)
        cells[self.surface] = OCCUPIED
        return OccupancyMap(geometry=self.geometry, cells=cells)

    def mav_occupancy(self, altitude_m: float) -> OccupancyMap:
        """The map a MAV flies in at ``altitude_m``: walls and surfaces not below it OCCUPIED.

        Raises:
            WorldError: the altitude is not a finite number > 0.
        """
        if not (math.isfinite(altitude_m) and altitude_m > 0):
            raise WorldError(f"altitude_m must be a finite number > 0, got {altitude_m}")
        cells = np.array(self.floor.cells)
        cells[self.heights_m >= altitude_m] = OCCUPIED
        return OccupancyMap(geometry=self.geometry, cells=cells)

    def surface_field(self) -> SurfaceField:
        """What the MAV sensors see (see :class:`SurfaceField`)."""
        top = self.heights_m.astype(np.float64)
        top[self.floor.cells == OCCUPIED] = np.inf
        top[self.floor.cells == UNKNOWN] = np.nan
        return SurfaceField(geometry=self.geometry, top_m=top)

    def elevated_truth(self) -> ElevatedMap:
        """The elevated layer fully known: SURFACE with heights on A, NO_SURFACE on other
        floor and wall cells, UNKNOWN outside the building."""
        states = np.where(self.surface, SURFACE, NO_SURFACE).astype(np.int8)
        states[self.floor.cells == UNKNOWN] = -1
        return ElevatedMap.from_arrays(
            self.geometry,
            states=states,
            heights_m=np.array(self.heights_m),
            detected=np.array(self.surface),
        )

    def reachable_surface(self, starts_xy: Sequence[Point]) -> npt.NDArray[np.bool_]:
        """Cells of A above floor 8-connected by air (free floor or surface) to a start: the
        elevated cells coverage counts, as FloorCoverage counts reachable floor.

        Raises:
            MapError: a start is not above a free floor cell.
        """
        cells = [self.geometry.world_to_cell(x, y) for x, y in starts_xy]
        air = reachable_free(self.floor, cells)
        result: npt.NDArray[np.bool_] = air & self.surface
        return result


def rasterise(
    polygon: Sequence[Point], geometry: GridGeometry, *, label: str = "polygon"
) -> npt.NDArray[np.bool_]:
    """``[iy, ix]`` cells whose centre lies inside the polygon (even-odd rule).

    A centre exactly on an edge counts by the half-open crossing rule (inside for the left
    and bottom edges of an axis-aligned rectangle, outside for the right and top ones), so
    two polygons that share an edge never both claim a cell.

    Raises:
        WorldError: a vertex lies outside the map's extent.
    """
    res = geometry.resolution_m
    x0, y0 = geometry.origin_x_m, geometry.origin_y_m
    x1, y1 = x0 + geometry.width * res, y0 + geometry.height * res
    for i, (x, y) in enumerate(polygon):
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            raise WorldError(
                f"{label}: vertex {i} ({x}, {y}) is outside the map [{x0}, {x1}] x [{y0}, {y1}] m"
            )
    xs = np.array([p[0] for p in polygon], dtype=np.float64)
    ys = np.array([p[1] for p in polygon], dtype=np.float64)
    mask = np.zeros((geometry.height, geometry.width), dtype=bool)
    c0 = max(math.floor((xs.min() - x0) / res) - 1, 0)
    c1 = min(math.ceil((xs.max() - x0) / res) + 1, geometry.width)
    r0 = max(math.floor((ys.min() - y0) / res) - 1, 0)
    r1 = min(math.ceil((ys.max() - y0) / res) + 1, geometry.height)
    cx = x0 + (np.arange(c0, c1) + 0.5) * res
    cy = y0 + (np.arange(r0, r1) + 0.5) * res
    px, py = np.meshgrid(cx, cy)
    inside = np.zeros(px.shape, dtype=bool)
    xj, yj = xs[-1], ys[-1]
    for xi, yi in zip(xs, ys, strict=True):
        # Crossing number: the edge (j, i) straddles the horizontal line through the point
        # (half-open in y), and the point lies left of the edge's crossing.
        straddles = (yi > py) != (yj > py)
        if yi != yj:
            x_cross = xi + (py - yi) * (xj - xi) / (yj - yi)
            inside ^= straddles & (px < x_cross)
        xj, yj = xi, yi
    mask[r0:r1, c0:c1] = inside
    return mask


def _signed_area(polygon: Sequence[Point]) -> float:
    total = 0.0
    for (xa, ya), (xb, yb) in zip(polygon, [*polygon[1:], polygon[0]], strict=True):
        total += xa * yb - xb * ya
    return total / 2.0


def _orient(a: Point, b: Point, c: Point) -> float:
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def _on_segment(a: Point, b: Point, p: Point) -> bool:
    return min(a[0], b[0]) <= p[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= p[1] <= max(a[1], b[1])


def _segments_touch(a: Point, b: Point, c: Point, d: Point) -> bool:
    """Whether closed segments ab and cd share a point."""
    o1, o2, o3, o4 = _orient(a, b, c), _orient(a, b, d), _orient(c, d, a), _orient(c, d, b)
    if ((o1 > 0 and o2 < 0) or (o1 < 0 and o2 > 0)) and (
        (o3 > 0 and o4 < 0) or (o3 < 0 and o4 > 0)
    ):
        return True
    return (
        (o1 == 0 and _on_segment(a, b, c))
        or (o2 == 0 and _on_segment(a, b, d))
        or (o3 == 0 and _on_segment(c, d, a))
        or (o4 == 0 and _on_segment(c, d, b))
    )


def _check_simple(polygon: Sequence[Point], label: str) -> None:
    """Raise WorldError unless the polygon is simple (no edge meets a non-adjacent one, no
    repeated vertex, adjacent edges meet only at their shared vertex) with non-zero area."""
    n = len(polygon)
    if len(set(polygon)) != n:
        raise WorldError(f"{label}: a vertex is repeated; give each corner once")
    edges = [(polygon[i], polygon[(i + 1) % n]) for i in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            a, b = edges[i]
            c, d = edges[j]
            adjacent = j == i + 1 or (i == 0 and j == n - 1)
            if adjacent:
                # They share one vertex; they may only meet there, which fails only when
                # they fold back over each other (collinear and overlapping).
                shared = b if j == i + 1 else a
                other_i = a if shared == b else b
                other_j = d if shared == c else c
                if _orient(other_i, shared, other_j) == 0 and (
                    _on_segment(shared, other_i, other_j) or _on_segment(shared, other_j, other_i)
                ):
                    raise WorldError(f"{label}: edges {i} and {j} fold back over each other")
                continue
            if _segments_touch(a, b, c, d):
                raise WorldError(
                    f"{label}: the polygon intersects itself (edges {i} and {j} meet); "
                    "list the vertices in order around the outline"
                )
    if _signed_area(polygon) == 0:
        raise WorldError(f"{label}: the polygon has zero area")
