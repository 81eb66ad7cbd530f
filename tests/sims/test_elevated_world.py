"""Worlds with an elevated layer: the loader's errors, rasterisation, the built-in worlds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gridmap.elevated import NO_SURFACE, SURFACE
from gridmap.errors import MapError
from gridmap.map_server import load_map
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from sims.elevated_world import ElevatedRegion, ElevatedWorld, WorldError, rasterise
from sims.furnish import furnish
from sims.world_file import load_world_file, world_yaml
from sims.worlds import (
    elevated_world_names,
    load_elevated_world,
    load_world,
    world_names,
)

GEO = GridGeometry(width=10, height=8, resolution_m=0.5)  # 5 m x 4 m from (0, 0)
SQUARE = "[[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]]"
REPO = Path(__file__).resolve().parents[2]


def write_room(folder: Path) -> Path:
    """A 10 x 8 map at 0.5 m: walls all round, a wall cell at (6, 4), unknown at (8, 6)."""
    image = np.full((8, 10), 254, dtype=np.uint8)
    image[0, :] = image[-1, :] = 0
    image[:, 0] = image[:, -1] = 0
    image[7 - 4, 6] = 0  # the image's top row is the map's far edge
    image[7 - 6, 8] = 205
    (folder / "room.pgm").write_bytes(b"P5\n10 8\n255\n" + image.tobytes())
    path = folder / "room.yaml"
    path.write_text(
        "image: room.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return path


def write_world(folder: Path, body: str) -> Path:
    """The room map and a world file ``body`` beside it."""
    write_room(folder)
    path = folder / "world.yaml"
    path.write_text(body)
    return path


def test_a_world_file_loads_and_rasterises(tmp_path: Path) -> None:
    """A 1 m square from (1, 1) at 0.5 m covers cells 2-3 x 2-3: the four centres inside."""
    world = load_world_file(
        write_world(
            tmp_path, f"map: room.yaml\nelevated:\n  - {{height_m: 0.7, polygon: {SQUARE}}}\n"
        )
    )
    expected = np.zeros((8, 10), dtype=bool)
    expected[2:4, 2:4] = True
    assert np.array_equal(world.surface, expected)
    assert world.heights_m[2, 2] == pytest.approx(0.7) and world.heights_m[0, 0] == 0
    assert world.regions[0].name == "region0" and world.regions[0].area_m2 == 1.0


def test_rasterise_hand_computed_triangle() -> None:
    """A right triangle (0,0)-(2,0)-(0,2) m at 0.5 m: centres with x + y < 2 (strictly)."""
    mask = rasterise([(0.0, 0.0), (2.0, 0.0), (0.0, 2.0)], GEO)
    centres = (np.arange(10) + 0.5) * 0.5
    xs, ys = np.meshgrid(centres, (np.arange(8) + 0.5) * 0.5)
    assert np.array_equal(mask, xs + ys < 2.0)
    assert int(mask.sum()) == 6  # rows of 3, 2, 1 cells


def test_rasterise_shared_edge_claims_each_cell_once() -> None:
    """Two rectangles sharing an edge through cell centres never both claim a cell."""
    left = rasterise([(0.25, 0.0), (1.25, 0.0), (1.25, 2.0), (0.25, 2.0)], GEO)
    right = rasterise([(1.25, 0.0), (2.25, 0.0), (2.25, 2.0), (1.25, 2.0)], GEO)
    assert not (left & right).any()
    assert int((left | right).sum()) == 4 * 4  # columns 0..3, rows 0..3


def test_rasterise_l_shape_hand_computed() -> None:
    """An L (concave) polygon covers the 3 cells of its arms at 0.5 m."""
    mask = rasterise([(1, 1), (2, 1), (2, 1.5), (1.5, 1.5), (1.5, 2), (1, 2)], GEO)
    assert sorted(map(tuple, np.argwhere(mask).tolist())) == [(2, 2), (2, 3), (3, 2)]


def test_desks_block_ugvs_not_mavs_walls_block_everyone(tmp_path: Path) -> None:
    """Surfaces are OCCUPIED for UGVs and free for MAVs; walls stay walls; region cells on a
    wall or unknown space are not surfaces."""
    body = one("height_m: 1.0, polygon: [[2.5, 1.5], [4.5, 1.5], [4.5, 3.5], [2.5, 3.5]]")
    world = load_world_file(write_world(tmp_path, body))
    assert not world.surface[4, 6]  # the wall cell inside the polygon
    assert world.surface[3, 5] and world.surface[4, 7]
    ugv = world.ugv_occupancy().cells
    assert ugv[3, 5] == OCCUPIED and ugv[4, 6] == OCCUPIED and ugv[1, 1] == FREE
    mav = world.mav_occupancy(1.5).cells
    assert mav[3, 5] == FREE and mav[4, 6] == OCCUPIED
    # Flying at or below a surface's height, the MAV cannot pass over it.
    assert world.mav_occupancy(1.0).cells[3, 5] == OCCUPIED
    field = world.surface_field().top_m
    assert field[3, 5] == 1.0 and np.isinf(field[4, 6]) and np.isnan(field[6, 8])
    truth = world.elevated_truth()
    assert truth.states[3, 5] == SURFACE and truth.states[1, 1] == NO_SURFACE
    assert truth.states[6, 8] == UNKNOWN


def test_reachable_surface_counts_air_connected_cells(tmp_path: Path) -> None:
    """From a start inside the room every surface cell is reachable by air."""
    world = load_world_file(
        write_world(
            tmp_path, f"map: room.yaml\nelevated:\n  - {{height_m: 0.7, polygon: {SQUARE}}}\n"
        )
    )
    assert np.array_equal(world.reachable_surface([(0.75, 0.75)]), world.surface)


HEAD = "map: room.yaml\nelevated:\n"


def one(region: str) -> str:
    """A world file with one region given in flow style."""
    return f"{HEAD}  - {{{region}}}\n"


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("elevated: []\n", "missing required keys: map"),
        ("map: room.yaml\n", "missing required keys: elevated"),
        ("map: room.yaml\nelevated: []\nstart: {}\n", "unknown keys start"),
        (one(f"polygon: {SQUARE}"), "missing required keys: height_m"),
        (one("height_m: 1.0"), "missing required keys: polygon"),
        (one(f"height_m: 1, polygon: {SQUARE}, colour: red"), "unknown keys colour"),
        (one(f"height_m: -0.5, polygon: {SQUARE}"), r"height_m must be > 0"),
        (one(f"height_m: 0, polygon: {SQUARE}"), r"height_m must be > 0"),
        (one(f"height_m: .nan, polygon: {SQUARE}"), "must be finite"),
        (one("height_m: 1, polygon: [[1, 1], [.nan, 1], [2, 2]]"), "must be finite"),
        (one("height_m: 1, polygon: [[1, 1], [2, 1]]"), "at least 3 vertices"),
        (one("height_m: 1, polygon: [[1, 1], [2, 2], [2, 1], [1, 2]]"), "intersects itself"),
        (one("height_m: 1, polygon: [[1, 1], [2, 1], [3, 1]]"), "fold back|zero area"),
        (one("height_m: 1, polygon: [[1, 1], [2, 1], [2, 1], [1, 2]]"), "repeated"),
        (one("height_m: 1, polygon: [[4, 1], [6, 1], [6, 2], [4, 2]]"), "outside the map"),
        (one("height_m: 1, polygon: [[1, 1], [1.2, 1], [1.2, 1.2]]"), "covers no free floor"),
        (one(f"height_m: one, polygon: {SQUARE}"), "must be a number"),
        ("map: room.yaml\nelevated: {height_m: 1}\n", "must be a list of regions"),
        ("map: room.yaml\nelevated: []\nstarts: {ugv: [[0.1, 0.1]]}\n", "UGV start"),
        ("map: room.yaml\nelevated: []\nstarts: {boat: []}\n", "unknown kinds boat"),
        (
            one(f"name: a, height_m: 1, polygon: {SQUARE}")
            + f"  - {{name: a, height_m: 1, polygon: {SQUARE}}}\n",
            "two regions are named",
        ),
        ("map: nowhere.yaml\nelevated: []\n", "'nowhere.yaml' not found"),
        (HEAD + "  - {height_m: 1, polygon: [[1, 1], [2, 1], [2", "not valid YAML"),
        ("- just\n- a list\n", "must be a mapping"),
    ],
)
def test_bad_world_files_say_what_is_wrong(tmp_path: Path, body: str, match: str) -> None:
    """Each malformed world file raises WorldError with a specific message."""
    with pytest.raises(WorldError, match=match):
        load_world_file(write_world(tmp_path, body))


def test_truncated_world_file_is_an_error(tmp_path: Path) -> None:
    """A world file cut at any byte is rejected (never loaded as a different world)."""
    good = f"map: room.yaml\nelevated:\n  - {{height_m: 0.7, polygon: {SQUARE}}}\n"
    path = write_world(tmp_path, good)
    whole = load_world_file(path)
    for cut in range(len(good) - 1):
        path.write_text(good[:cut])
        try:
            world = load_world_file(path)
        except MapError:
            continue
        # Only a cut that still parses to the same document may load.
        assert np.array_equal(world.surface, whole.surface), good[:cut]


def test_world_error_is_a_map_error() -> None:
    """Callers that catch MapError (the CLI) also catch world-file errors."""
    assert issubclass(WorldError, MapError)


def test_world_yaml_round_trips(tmp_path: Path) -> None:
    """world_yaml writes a file that loads back to the same regions and starts."""
    write_room(tmp_path)
    regions = (
        ElevatedRegion(name="t1", polygon=((1.0, 1.0), (2.0, 1.0), (2.0, 2.0)), height_m=0.75),
        ElevatedRegion(name="t 2", polygon=((3.0, 1.0), (4.0, 1.0), (4.0, 2.5)), height_m=1.1),
    )
    path = tmp_path / "w.yaml"
    path.write_text(world_yaml(map_ref="room.yaml", regions=regions, description='a "room"'))
    assert load_world_file(path).regions == regions


def test_load_world_accepts_a_world_file_path(tmp_path: Path) -> None:
    """load_world on a world file gives the floor truth for UGVs."""
    path = write_world(
        tmp_path, f"map: room.yaml\nelevated:\n  - {{height_m: 0.7, polygon: {SQUARE}}}\n"
    )
    cells = load_world(str(path)).cells
    assert cells[2, 2] == OCCUPIED and cells[1, 1] == FREE


def test_built_in_elevated_worlds_are_separate_from_floor_worlds() -> None:
    """Three or more elevated worlds ship; world_names still lists only floor worlds."""
    names = elevated_world_names()
    assert {"office_desks", "small_house_desks", "bookstore_desks"} <= set(names)
    assert not set(names) & set(world_names())
    assert "room_with_corner" in world_names()


@pytest.mark.parametrize("name", ["office_desks", "small_house_desks", "bookstore_desks"])
def test_built_in_elevated_world_is_what_its_provenance_says(name: str) -> None:
    """Each built-in elevated world is its shared source map furnished with seed 0, and
    load_world gives its UGV floor truth."""
    folder = REPO / "sims" / "worlds" / name
    provenance = (folder / "PROVENANCE.md").read_text(encoding="utf-8")
    assert "Licence: MIT-0" in provenance or "Licence: BSD" in provenance
    world = load_elevated_world(name)
    sources = {
        "office_desks": "explore_bench/room_with_corner.yaml",
        "small_house_desks": "aws_small_house/map.yaml",
        "bookstore_desks": "aws_bookstore/map.yaml",
    }
    source = load_map(REPO / "tests" / "data" / "maps" / sources[name])
    assert world.floor == source
    assert world.regions == furnish(source, len(world.regions), np.random.default_rng(0))
    assert world.surface.any()
    assert load_world(name) == world.ugv_occupancy()


def test_unknown_elevated_world_lists_the_names() -> None:
    """An unknown name raises MapError listing the built-in elevated worlds."""
    with pytest.raises(MapError, match="office_desks"):
        load_elevated_world("atlantis")


def test_overlapping_regions_take_the_taller_surface() -> None:
    """Where two regions overlap, the cell's height is the taller one."""
    image = np.full((8, 10), FREE, dtype=np.int8)
    from gridmap.occupancy import OccupancyMap

    floor = OccupancyMap(geometry=GEO, cells=image)
    low = ElevatedRegion(name="low", polygon=((1, 1), (3, 1), (3, 2), (1, 2)), height_m=0.5)
    high = ElevatedRegion(name="high", polygon=((2, 1), (4, 1), (4, 2), (2, 2)), height_m=0.9)
    world = ElevatedWorld(name="w", floor=floor, regions=(low, high))
    assert world.heights_m[2, 2] == pytest.approx(0.5)
    assert world.heights_m[2, 4] == pytest.approx(0.9)
    assert world.heights_m[2, 6] == pytest.approx(0.9)


def test_the_documented_example_loads(tmp_path: Path) -> None:
    """The world file shown in docs/worlds.md loads (with a room map beside it)."""
    text = (REPO / "docs" / "worlds.md").read_text(encoding="utf-8")
    example = text.split("```yaml\n", 1)[1].split("```", 1)[0]
    world = load_world_file(write_world(tmp_path, example))
    assert [r.name for r in world.regions] == ["desk1", "table"]
    assert len(world.starts.ugv) == 2 and len(world.starts.mav) == 1


def test_world_without_regions_has_zero_layers_and_its_floor(tmp_path: Path) -> None:
    """Without regions: heights 0, no surface, read-only, and the UGV floor is the map."""
    floor = load_map(write_room(tmp_path))
    world = ElevatedWorld(name="room", floor=floor, regions=())
    shape = (GEO.height, GEO.width)
    assert world.heights_m.shape == shape and world.heights_m.dtype == np.float32
    assert not world.heights_m.any() and not world.heights_m.flags.writeable
    assert world.surface.shape == shape and not world.surface.any()
    assert world.ugv_occupancy() is floor
    assert world.mav_occupancy(1.0) == floor
    top = np.zeros(shape)
    top[floor.cells == OCCUPIED] = np.inf
    top[floor.cells == UNKNOWN] = np.nan
    assert np.array_equal(world.surface_field().top_m, top, equal_nan=True)
