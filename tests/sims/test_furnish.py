"""Furnishing: deterministic by seed, pieces on free floor, the UGVs' space kept connected."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from gridmap.occupancy import OccupancyMap
from gridmap.traversability import inflate
from protocol.grid import FREE, OCCUPIED, GridGeometry
from sims.elevated_world import ElevatedWorld, rasterise
from sims.furnish import FurnishConfig, FurnishError, furnish
from sims.worlds import load_world

GEO = GridGeometry(width=40, height=24, resolution_m=0.1)


def two_rooms() -> OccupancyMap:
    """Two 2 m x 2.2 m rooms joined by a 0.6 m door: the door must never be blocked."""
    cells = np.full((24, 40), FREE, dtype=np.int8)
    cells[0, :] = cells[-1, :] = OCCUPIED
    cells[:, 0] = cells[:, -1] = OCCUPIED
    cells[:, 20] = OCCUPIED
    cells[9:15, 20] = FREE
    return OccupancyMap(geometry=GEO, cells=cells)


def components(floor: OccupancyMap, world: ElevatedWorld, radius_m: float) -> int:
    """8-connected parts of the UGV-passable floor with the furniture."""
    passable = inflate(
        np.asarray(world.ugv_occupancy().cells), floor.geometry.resolution_m, radius_m
    )
    return int(ndimage.label(passable, structure=np.ones((3, 3), dtype=bool))[1])


def test_same_seed_same_furniture() -> None:
    """Two generators of one seed give identical pieces; another seed gives others."""
    floor = two_rooms()
    config = FurnishConfig(length_m=(0.4, 1.0), width_m=(0.3, 0.6), gap_m=0.1)
    a = furnish(floor, 4, np.random.default_rng(7), config=config)
    b = furnish(floor, 4, np.random.default_rng(7), config=config)
    c = furnish(floor, 4, np.random.default_rng(8), config=config)
    assert a == b
    assert a != c


@pytest.mark.parametrize("seed", range(6))
def test_pieces_lie_on_free_floor_and_keep_the_door_open(seed: int) -> None:
    """Every piece covers free cells only, pieces do not overlap, the UGV space is one part."""
    floor = two_rooms()
    config = FurnishConfig(length_m=(0.4, 1.0), width_m=(0.3, 0.6), gap_m=0.1)
    regions = furnish(floor, 4, np.random.default_rng(seed), config=config)
    assert len(regions) == 4
    masks = [rasterise(r.polygon, GEO) for r in regions]
    assert sum(int(m.sum()) for m in masks) == int(np.logical_or.reduce(masks).sum())
    for mask, region in zip(masks, regions, strict=True):
        assert mask.any() and bool(np.all(floor.cells[mask] == FREE))
        assert config.height_m[0] <= region.height_m <= config.height_m[1]
    world = ElevatedWorld(name="two_rooms", floor=floor, regions=regions)
    assert components(floor, world, config.ugv_radius_m) == 1


def dumbbell() -> OccupancyMap:
    """Two 1.2 m rooms joined by a 3 m corridor 0.8 m wide (a piece in it would cut it)."""
    cells = np.full((14, 56), OCCUPIED, dtype=np.int8)
    cells[1:13, 1:13] = FREE
    cells[1:13, 43:55] = FREE
    cells[3:11, 13:43] = FREE
    return OccupancyMap(geometry=GridGeometry(width=56, height=14, resolution_m=0.1), cells=cells)


@pytest.mark.parametrize("seed", range(8))
def test_a_corridor_is_never_furnished_shut(seed: int) -> None:
    """In the dumbbell the corridor holds most candidate cells, yet the UGV space stays one."""
    floor = dumbbell()
    config = FurnishConfig(length_m=(0.5, 0.5), width_m=(0.5, 0.5), gap_m=0.0)
    regions = furnish(floor, 1, np.random.default_rng(seed), config=config)
    world = ElevatedWorld(name="dumbbell", floor=floor, regions=regions)
    assert components(floor, world, config.ugv_radius_m) == 1


def test_no_room_for_the_pieces_is_an_error() -> None:
    """Pieces larger than the free floor raise FurnishError saying how many were placed."""
    cells = np.full((10, 10), OCCUPIED, dtype=np.int8)
    cells[1:5, 1:5] = FREE
    floor = OccupancyMap(geometry=GridGeometry(width=10, height=10, resolution_m=0.1), cells=cells)
    config = FurnishConfig(length_m=(0.6, 0.6), width_m=(0.6, 0.6), attempts_per_piece=20)
    with pytest.raises(FurnishError, match="placed 0 of 1 pieces in 20 attempts"):
        furnish(floor, 1, np.random.default_rng(0), config=config)


def test_existing_regions_are_avoided() -> None:
    """Pieces added to an already furnished map do not overlap the old ones."""
    floor = two_rooms()
    config = FurnishConfig(length_m=(0.4, 0.8), width_m=(0.3, 0.5), gap_m=0.0)
    first = furnish(floor, 2, np.random.default_rng(1), config=config)
    more = furnish(floor, 2, np.random.default_rng(2), config=config, existing=first)
    old = np.logical_or.reduce([rasterise(r.polygon, GEO) for r in first])
    new = np.logical_or.reduce([rasterise(r.polygon, GEO) for r in more])
    assert not (old & new).any()
    assert [r.name for r in more] == ["desk3", "desk4"]


def test_a_real_map_furnished_stays_connected() -> None:
    """The small house with 12 pieces keeps its largest UGV part whole."""
    floor = load_world("aws_small_house")
    radius = FurnishConfig().ugv_radius_m
    regions = furnish(floor, 12, np.random.default_rng(3))
    world = ElevatedWorld(name="house", floor=floor, regions=regions)
    eight = np.ones((3, 3), dtype=bool)
    before, _ = ndimage.label(inflate(np.asarray(floor.cells), 0.05, radius), structure=eight)
    largest = before == np.argmax(np.bincount(before.ravel())[1:]) + 1
    after = inflate(np.asarray(world.ugv_occupancy().cells), 0.05, radius)
    labels, _ = ndimage.label(after & largest, structure=eight)
    assert len(np.unique(labels[after & largest])) == 1


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"length_m": (1.0, 0.5)}, "length_m"),
        ({"height_m": (0.0, 1.0)}, "height_m"),
        ({"gap_m": -1.0}, "gap_m"),
        ({"ugv_radius_m": float("nan")}, "ugv_radius_m"),
        ({"attempts_per_piece": 0}, "attempts_per_piece"),
    ],
)
def test_bad_config_is_rejected(kwargs: dict[str, object], match: str) -> None:
    """Out-of-range furnishing parameters raise FurnishError naming the field."""
    with pytest.raises(FurnishError, match=match):
        FurnishConfig(**kwargs)  # type: ignore[arg-type]


def test_negative_count_is_rejected() -> None:
    """n < 0 raises FurnishError."""
    with pytest.raises(FurnishError, match="n must be >= 0"):
        furnish(two_rooms(), -1, np.random.default_rng(0))
