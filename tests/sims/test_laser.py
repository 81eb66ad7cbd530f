"""Tests for sims.laser: the simulated 2-D laser range finder."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gridmap.occupancy import OccupancyMap
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from sims.errors import SensorError, SimError
from sims.laser import LaserConfig, LaserScanner
from sims.worlds import DEFAULT_WORLD, load_world


def box(width: int, height: int, resolution_m: float = 0.1) -> OccupancyMap:
    """A free rectangle surrounded by a one-cell wall."""
    cells = np.full((height, width), OCCUPIED, dtype=np.int8)
    cells[1:-1, 1:-1] = FREE
    geometry = GridGeometry(width=width, height=height, resolution_m=resolution_m)
    return OccupancyMap(geometry=geometry, cells=cells)


def as_dict(result: tuple[npt.NDArray[np.int64], npt.NDArray[np.int8]]) -> dict[int, int]:
    """Scan result as {flat index: value}."""
    indices, values = result
    return dict(zip(indices.tolist(), values.tolist(), strict=True))


def cells_of(occupancy: OccupancyMap, result: dict[int, int], value: int) -> set[tuple[int, int]]:
    """The (ix, iy) cells reported with a value."""
    width = occupancy.geometry.width
    return {(i % width, i // width) for i, v in result.items() if v == value}


def oracle_scan(
    truth: OccupancyMap, config: LaserConfig, x_m: float, y_m: float, yaw_rad: float
) -> dict[int, int]:
    """Ray walk one crossing at a time, crossings sorted by distance (ties: y first)."""
    geo = truth.geometry
    gx, gy = (x_m - geo.origin_x_m) / geo.resolution_m, (y_m - geo.origin_y_m) / geo.resolution_m
    ix0, iy0 = math.floor(gx), math.floor(gy)
    range_cells = config.range_m / geo.resolution_m
    seen = {geo.flat_index(ix0, iy0): FREE}
    for offset in config.ray_offsets_rad():
        angle = yaw_rad + float(offset)
        events: list[tuple[float, int]] = []
        for axis, (g, i0, d) in enumerate(((gx, ix0, math.cos(angle)), (gy, iy0, math.sin(angle)))):
            mag = max(abs(d), 1e-12)
            t0 = ((g - i0) if d < 0 else (i0 + 1 - g)) / mag
            k = 0
            while t0 + k / mag <= range_cells:
                # Sort key kind: y crossings (0) before x crossings (1) at equal distance.
                events.append((t0 + k / mag, 1 - axis))
                k += 1
        ix, iy = ix0, iy0
        step_x = -1 if math.cos(angle) < 0 else 1
        step_y = -1 if math.sin(angle) < 0 else 1
        for _, kind in sorted(events):
            if kind == 1:
                ix += step_x
            else:
                iy += step_y
            value = int(truth.cells[iy, ix]) if geo.contains(ix, iy) else UNKNOWN
            if value != FREE:
                if value == OCCUPIED:
                    seen[geo.flat_index(ix, iy)] = OCCUPIED
                break
            seen[geo.flat_index(ix, iy)] = FREE
    return seen


def test_ray_along_x_hits_the_wall_cell() -> None:
    """A ray along +x from the box centre passes every cell and hits the wall cell."""
    occupancy = box(41, 41)
    result = as_dict(LaserScanner(LaserConfig(range_m=5.0)).scan(occupancy, 2.05, 2.05, 0.0))
    row = [result.get(occupancy.geometry.flat_index(ix, 20)) for ix in range(20, 41)]
    assert row == [FREE] * 20 + [OCCUPIED]


def test_hits_are_where_rays_meet_the_walls() -> None:
    """Each hit cell contains the analytic point where some ray first reaches a wall."""
    occupancy = box(31, 21, resolution_m=0.1)
    x0, y0 = 1.23, 0.87
    config = LaserConfig(range_m=10.0, angular_resolution_rad=math.radians(7.0))
    result = as_dict(LaserScanner(config).scan(occupancy, x0, y0, 0.0))
    expected: set[tuple[int, int]] = set()
    inner_x, inner_y = (0.1, 3.0), (0.1, 2.0)  # the free interior, in metres
    for offset in config.ray_offsets_rad():
        dx, dy = math.cos(offset), math.sin(offset)
        tx = (inner_x[1] - x0) / dx if dx > 0 else (inner_x[0] - x0) / dx if dx < 0 else math.inf
        ty = (inner_y[1] - y0) / dy if dy > 0 else (inner_y[0] - y0) / dy if dy < 0 else math.inf
        t = min(tx, ty) + 1e-9
        expected.add(occupancy.geometry.world_to_cell(x0 + t * dx, y0 + t * dy))
    assert cells_of(occupancy, result, OCCUPIED) == expected


def test_range_limits_what_is_seen() -> None:
    """In open space a ray along +x sees exactly range/resolution cells past its own."""
    occupancy = box(201, 201)
    result = as_dict(LaserScanner(LaserConfig(range_m=3.0)).scan(occupancy, 10.05, 10.05, 0.0))
    row = [ix for ix in range(100, 201) if occupancy.geometry.flat_index(ix, 100) in result]
    assert row == list(range(100, 131))
    assert OCCUPIED not in result.values()


def test_nothing_behind_a_wall_is_seen() -> None:
    """A wall splitting the box hides the far side completely."""
    occupancy = box(41, 21)
    cells = occupancy.cells.copy()
    cells[:, 25] = OCCUPIED
    split = OccupancyMap(geometry=occupancy.geometry, cells=cells)
    result = as_dict(LaserScanner(LaserConfig()).scan(split, 1.05, 1.05, 0.3))
    assert max(ix for ix, _ in cells_of(split, result, OCCUPIED)) == 25
    assert all(ix < 25 for ix, _ in cells_of(split, result, FREE))


def test_unknown_cells_stop_rays_unreported() -> None:
    """An opening onto unknown space stops rays there and reports no unknown cell."""
    occupancy = box(41, 21)
    cells = occupancy.cells.copy()
    cells[5:15, 40] = UNKNOWN
    cells[5:15, 39] = UNKNOWN
    opened = OccupancyMap(geometry=occupancy.geometry, cells=cells)
    indices, _ = LaserScanner(LaserConfig()).scan(opened, 2.05, 1.05, 0.0)
    assert set(opened.cells.ravel()[indices].tolist()) <= {FREE, OCCUPIED}


def test_result_is_sorted_unique_and_true_to_the_map() -> None:
    """On the default world indices increase strictly and values match the truth."""
    truth = load_world(DEFAULT_WORLD)
    scanner = LaserScanner(LaserConfig())
    free = np.argwhere(truth.cells == FREE)
    rng = np.random.default_rng(7)
    for iy, ix in free[rng.choice(len(free), size=5, replace=False)]:
        x, y = truth.geometry.cell_to_world(int(ix), int(iy))
        indices, values = scanner.scan(truth, x, y, float(rng.uniform(-math.pi, math.pi)))
        assert indices.dtype == np.int64
        assert values.dtype == np.int8
        assert np.all(np.diff(indices) > 0)
        np.testing.assert_array_equal(truth.cells.ravel()[indices], values)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), yaw=st.floats(-math.pi, math.pi))
def test_matches_a_one_crossing_at_a_time_walk(seed: int, yaw: float) -> None:
    """The vectorised walk reports the same cells as a sequential ray walk."""
    rng = np.random.default_rng(seed)
    cells = rng.choice(np.array([FREE, FREE, FREE, OCCUPIED, UNKNOWN], dtype=np.int8), (12, 15))
    cells[6, 7] = FREE
    truth = OccupancyMap(
        geometry=GridGeometry(width=15, height=12, resolution_m=0.25, origin_x_m=-1.0),
        cells=cells,
    )
    x, y = -1.0 + (7 + rng.uniform()) * 0.25, (6 + rng.uniform()) * 0.25
    config = LaserConfig(range_m=2.0, angular_resolution_rad=math.radians(9.0))
    got = as_dict(LaserScanner(config).scan(truth, x, y, yaw))
    assert got == oracle_scan(truth, config, x, y, yaw)


def test_scans_are_deterministic() -> None:
    """The same pose gives the same result, from one scanner or a fresh one."""
    truth = load_world(DEFAULT_WORLD)
    first = LaserScanner(LaserConfig()).scan(truth, 0.0, 0.0, 1.0)
    again = LaserScanner(LaserConfig()).scan(truth, 0.0, 0.0, 1.0)
    np.testing.assert_array_equal(first[0], again[0])
    np.testing.assert_array_equal(first[1], again[1])


@pytest.mark.parametrize(
    "pose", [(math.nan, 1.0, 0.0), (1.0, math.inf, 0.0), (1.0, 1.0, -math.inf)]
)
def test_non_finite_pose_is_rejected(pose: tuple[float, float, float]) -> None:
    """NaN or infinite pose components raise SensorError."""
    with pytest.raises(SensorError, match="must be finite"):
        LaserScanner(LaserConfig()).scan(box(5, 5), *pose)


def test_pose_off_the_grid_is_rejected() -> None:
    """A sensor outside the grid raises SensorError."""
    with pytest.raises(SensorError, match="off the map grid"):
        LaserScanner(LaserConfig()).scan(box(5, 5), -0.2, 0.2, 0.0)


def test_sensor_inside_a_wall_sees_only_that_cell() -> None:
    """From an occupied cell the only report is that cell, occupied."""
    result = as_dict(LaserScanner(LaserConfig()).scan(box(5, 5), 0.05, 0.05, 0.0))
    assert result == {0: OCCUPIED}


def test_sensor_error_is_a_sim_error() -> None:
    """SensorError derives from the package root SimError."""
    assert issubclass(SensorError, SimError)


def test_default_config_has_one_ray_per_degree() -> None:
    """A full circle at 1 degree has 360 distinct rays."""
    offsets = LaserConfig().ray_offsets_rad()
    assert len(offsets) == 360
    assert len(np.unique(np.round(offsets, 9))) == 360


def test_partial_field_of_view_spans_both_edges() -> None:
    """A 90 degree field of view at 1 degree has 91 rays from -45 to +45 degrees."""
    offsets = LaserConfig(fov_rad=math.radians(90.0)).ray_offsets_rad()
    assert len(offsets) == 91
    assert offsets[0] == pytest.approx(-math.pi / 4)
    assert offsets[-1] == pytest.approx(math.pi / 4)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"range_m": 0.0}, "range_m must be"),
        ({"range_m": math.nan}, "range_m must be"),
        ({"fov_rad": 7.0}, "fov_rad must be"),
        ({"angular_resolution_rad": 0.0}, "angular_resolution_rad must be"),
        ({"angular_resolution_rad": 1.0, "fov_rad": 0.5}, "angular_resolution_rad must be"),
    ],
)
def test_config_is_validated(kwargs: dict[str, float], message: str) -> None:
    """Out-of-range configuration values raise SensorError."""
    with pytest.raises(SensorError, match=message):
        LaserConfig(**kwargs)
