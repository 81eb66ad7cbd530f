"""The compiled laser walk (sims.ray_walk) against the walk of every crossing it replaced."""

from __future__ import annotations

import math
import threading

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gridmap.occupancy import OccupancyMap
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from sims.laser import LaserConfig, LaserScanner
from sims.worlds import load_world, world_names
from tests.sims.laser_oracle import reference_scan

Scan = tuple[npt.NDArray[np.int64], npt.NDArray[np.int8]]


def assert_same(got: Scan, want: Scan) -> None:
    """Same indices and values, with the same dtypes."""
    assert got[0].dtype == want[0].dtype == np.int64
    assert got[1].dtype == want[1].dtype == np.int8
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])


def random_grid(
    rng: np.random.Generator, free_share: float, size: tuple[int, int]
) -> npt.NDArray[np.int8]:
    """Free cells with walls and unknown cells scattered among them."""
    draw = rng.uniform(size=size)
    cells = np.full(size, FREE, dtype=np.int8)
    cells[draw > free_share] = OCCUPIED
    cells[draw > free_share + (1.0 - free_share) * 0.7] = UNKNOWN
    return cells


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    free_share=st.sampled_from([0.5, 0.9, 0.98, 1.0]),
    range_m=st.floats(0.05, 4.0),
    step_deg=st.sampled_from([1.0, 3.0, 7.5, 45.0]),
    yaw=st.floats(-math.pi, math.pi),
)
def test_matches_the_full_walk_on_random_grids(
    seed: int, free_share: float, range_m: float, step_deg: float, yaw: float
) -> None:
    """On random grids and poses the compiled walk reports exactly the full walk's cells."""
    rng = np.random.default_rng(seed)
    cells = random_grid(rng, free_share, (int(rng.integers(3, 90)), int(rng.integers(3, 90))))
    geometry = GridGeometry(
        width=cells.shape[1], height=cells.shape[0], resolution_m=0.05, origin_x_m=-0.7
    )
    ix, iy = int(rng.integers(0, geometry.width)), int(rng.integers(0, geometry.height))
    cells[iy, ix] = FREE
    truth = OccupancyMap(geometry=geometry, cells=cells)
    x, y = -0.7 + (ix + rng.uniform()) * 0.05, (iy + rng.uniform()) * 0.05
    config = LaserConfig(range_m=range_m, angular_resolution_rad=math.radians(step_deg))
    got = LaserScanner(config).scan(truth, x, y, yaw)
    assert_same(got, reference_scan(truth, config, x, y, yaw))


@pytest.mark.parametrize("corner", [(0.0, 0.0), (0.0, 0.5), (0.5, 0.0), (1e-13, 1.0 - 1e-13)])
@pytest.mark.parametrize("yaw", [0.0, math.pi / 4, math.pi / 2, -3 * math.pi / 4, 1e-13])
def test_matches_the_full_walk_on_grid_lines(corner: tuple[float, float], yaw: float) -> None:
    """From grid lines and corners, with rays through corners (ties), the cells agree."""
    rng = np.random.default_rng(3)
    cells = random_grid(rng, 0.93, (60, 70))
    cells[30, 35] = FREE
    truth = OccupancyMap(geometry=GridGeometry(width=70, height=60, resolution_m=1.0), cells=cells)
    x, y = 35.0 + corner[0], 30.0 + corner[1]
    config = LaserConfig(range_m=40.0, angular_resolution_rad=math.radians(15.0))
    assert_same(
        LaserScanner(config).scan(truth, x, y, yaw), reference_scan(truth, config, x, y, yaw)
    )


@pytest.mark.parametrize("name", world_names())
def test_matches_the_full_walk_on_the_built_in_worlds(name: str) -> None:
    """From free cells of every built-in world the default laser sees the same cells."""
    truth = load_world(name)
    free = np.argwhere(truth.cells == FREE)
    rng = np.random.default_rng(11)
    scanner = LaserScanner(LaserConfig())
    for iy, ix in free[rng.choice(len(free), size=12, replace=False)]:
        x, y = truth.geometry.cell_to_world(int(ix), int(iy))
        yaw = float(rng.uniform(-math.pi, math.pi))
        want = reference_scan(truth, scanner.config, x, y, yaw)
        assert_same(scanner.scan(truth, x, y, yaw), want)


def test_matches_the_full_walk_with_a_partial_field_of_view() -> None:
    """A 120 degree field of view at half a degree sees what the full walk sees."""
    truth = load_world("nav2_depot")
    config = LaserConfig(fov_rad=math.radians(120.0), angular_resolution_rad=math.radians(0.5))
    free = np.argwhere(truth.cells == FREE)
    rng = np.random.default_rng(5)
    for iy, ix in free[rng.choice(len(free), size=8, replace=False)]:
        x, y = truth.geometry.cell_to_world(int(ix), int(iy))
        want = reference_scan(truth, config, x, y, 0.4)
        assert_same(LaserScanner(config).scan(truth, x, y, 0.4), want)


def test_a_scanner_moved_between_maps_sees_each_map() -> None:
    """Scans alternating between two maps of different widths match fresh scanners'."""
    small, wide = load_world("corridor"), load_world("nav2_depot")
    scanner = LaserScanner(LaserConfig())
    for truth in (small, wide, small):
        iy, ix = np.argwhere(truth.cells == FREE)[len(np.argwhere(truth.cells == FREE)) // 2]
        x, y = truth.geometry.cell_to_world(int(ix), int(iy))
        assert_same(
            scanner.scan(truth, x, y, 0.2), LaserScanner(LaserConfig()).scan(truth, x, y, 0.2)
        )


def test_threads_sharing_a_scanner_see_what_one_thread_sees() -> None:
    """Four threads scanning through one scanner get the single-threaded results."""
    truth = load_world("nav2_depot")
    scanner = LaserScanner(LaserConfig())
    free = np.argwhere(truth.cells == FREE)
    rng = np.random.default_rng(9)
    poses = [(*truth.geometry.cell_to_world(int(ix), int(iy)), float(rng.uniform(-3, 3)))
             for iy, ix in free[rng.choice(len(free), size=24, replace=False)]]  # fmt: skip
    want = [LaserScanner(LaserConfig()).scan(truth, *pose) for pose in poses]
    got: dict[int, list[Scan]] = {}

    def run(worker: int) -> None:
        got[worker] = [scanner.scan(truth, *pose) for pose in poses]

    threads = [threading.Thread(target=run, args=(w,)) for w in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=60)
    assert sorted(got) == [0, 1, 2, 3]
    for results in got.values():
        for result, expected in zip(results, want, strict=True):
            assert_same(result, expected)


def test_threads_scanning_at_once_see_what_the_full_walk_sees() -> None:
    """Two threads scanning a built-in house at once (the walk releases the GIL) each
    get the full walk's cells."""
    truth = load_world("aws_small_house")
    free = np.argwhere(truth.cells == FREE)
    rng = np.random.default_rng(13)
    poses = [(*truth.geometry.cell_to_world(int(ix), int(iy)), float(rng.uniform(-3, 3)))
             for iy, ix in free[rng.choice(len(free), size=40, replace=False)]]  # fmt: skip
    scanner = LaserScanner(LaserConfig())
    want = [reference_scan(truth, scanner.config, *pose) for pose in poses]
    got: dict[int, list[Scan]] = {}
    start = threading.Barrier(2)

    def run(worker: int) -> None:
        start.wait(timeout=60)
        got[worker] = [scanner.scan(truth, *pose) for pose in poses[worker::2]]

    threads = [threading.Thread(target=run, args=(w,)) for w in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=60)
    assert sorted(got) == [0, 1]
    for worker, results in got.items():
        for result, expected in zip(results, want[worker::2], strict=True):
            assert_same(result, expected)


@pytest.mark.parametrize("yaw", [-3 * math.pi / 4, -math.pi / 4, math.pi / 4, 3 * math.pi / 4])
@pytest.mark.parametrize("seed", range(6))
def test_matches_the_full_walk_from_a_grid_corner(yaw: float, seed: int) -> None:
    """A ray leaving a grid corner crosses both grid lines at once (a tie, y first) and
    counts crossings from -1: with a one-ray laser, the same cells as the full walk."""
    rng = np.random.default_rng(seed)
    cells = random_grid(rng, 0.6, (9, 9))
    cells[4, 4] = FREE
    truth = OccupancyMap(geometry=GridGeometry(width=9, height=9, resolution_m=1.0), cells=cells)
    config = LaserConfig(range_m=6.0, fov_rad=1e-9, angular_resolution_rad=1e-9)
    want = reference_scan(truth, config, 4.0, 4.0, yaw)
    assert_same(LaserScanner(config).scan(truth, 4.0, 4.0, yaw), want)
