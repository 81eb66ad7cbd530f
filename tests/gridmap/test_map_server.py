"""Tests for gridmap.map_server: ROS map_server loading, OccupancyMap, built-in worlds."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
import yaml

from gridmap.errors import GridMapError, MapError
from gridmap.map_server import load_map
from gridmap.occupancy import OccupancyMap, reachable_free
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from sims.worlds import DEFAULT_WORLD, load_world, world_names
from tests.conftest import TEST_DATA

SHARED_MAPS = TEST_DATA / "maps"
BUILT_IN = ("room_with_corner", "loop_with_corridor", "corridor", "aws_small_house", "nav2_depot")


def pgm_p5(pixels: npt.NDArray[np.int64], maxval: int = 255, comment: bool = False) -> bytes:
    """Binary PGM bytes for an image given in image order (row 0 at the top)."""
    height, width = pixels.shape
    header = b"P5\n" + (b"# made by a test\n" if comment else b"")
    header += f"{width} {height}\n{maxval}\n".encode()
    dtype = np.dtype(np.uint8) if maxval < 256 else np.dtype(">u2")
    return header + pixels.astype(dtype).tobytes()


def write_map(
    tmp_path: Path,
    pixels: npt.NDArray[np.int64] | None = None,
    *,
    image_bytes: bytes | None = None,
    **overrides: Any,
) -> Path:
    """Write map.yaml + map.pgm in tmp_path; overrides replace (or, as None, drop) keys."""
    if image_bytes is None:
        image_bytes = pgm_p5(pixels if pixels is not None else np.full((2, 3), 254))
    (tmp_path / "map.pgm").write_bytes(image_bytes)
    doc: dict[str, Any] = {
        "image": "map.pgm",
        "resolution": 0.1,
        "origin": [1.0, -2.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    for key, value in overrides.items():
        if value is None:
            doc.pop(key, None)
        else:
            doc[key] = value
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def test_trinary_thresholds_follow_map_server(tmp_path: Path) -> None:
    """Black is occupied, near-white free, map_saver grey (205) unknown."""
    pixels = np.array([[0, 254, 205, 80, 100, 210]])
    cells = load_map(write_map(tmp_path, pixels)).cells
    assert cells.tolist() == [[OCCUPIED, FREE, UNKNOWN, OCCUPIED, UNKNOWN, FREE]]


def test_negate_inverts_occupancy(tmp_path: Path) -> None:
    """With negate: 1 white pixels are occupied and black ones free."""
    pixels = np.array([[0, 255, 50]])
    cells = load_map(write_map(tmp_path, pixels, negate=1)).cells
    assert cells.tolist() == [[FREE, OCCUPIED, UNKNOWN]]


def test_rows_are_flipped_so_row_zero_is_at_the_origin(tmp_path: Path) -> None:
    """The image's bottom row becomes cells[0]."""
    pixels = np.array([[0, 0], [254, 254], [205, 205]])
    cells = load_map(write_map(tmp_path, pixels)).cells
    assert cells[:, 0].tolist() == [UNKNOWN, FREE, OCCUPIED]


def test_geometry_comes_from_yaml_and_image(tmp_path: Path) -> None:
    """Width, height, resolution and origin are taken from the files."""
    occupancy = load_map(write_map(tmp_path, np.full((4, 7), 254)))
    assert occupancy.geometry == GridGeometry(
        width=7, height=4, resolution_m=0.1, origin_x_m=1.0, origin_y_m=-2.0
    )


def test_sixteen_bit_pgm_uses_maxval(tmp_path: Path) -> None:
    """A 16-bit P5 image is scaled by its maxval before thresholding."""
    pixels = np.array([[0, 65535, 52000]])
    image = pgm_p5(pixels, maxval=65535)
    cells = load_map(write_map(tmp_path, image_bytes=image)).cells
    assert cells.tolist() == [[OCCUPIED, FREE, UNKNOWN]]


def test_ascii_pgm_with_comments(tmp_path: Path) -> None:
    """P2 images parse, with comments in the header and among the pixels."""
    image = b"P2\n# a comment\n3 1 # width height\n255\n0 254 # trailing\n205\n"
    cells = load_map(write_map(tmp_path, image_bytes=image)).cells
    assert cells.tolist() == [[OCCUPIED, FREE, UNKNOWN]]


def test_header_comment_in_binary_pgm(tmp_path: Path) -> None:
    """A comment line between magic and size is skipped in P5 images."""
    image = pgm_p5(np.array([[0, 254], [205, 0]]), comment=True)
    cells = load_map(write_map(tmp_path, image_bytes=image)).cells
    assert cells.tolist() == [[UNKNOWN, OCCUPIED], [OCCUPIED, FREE]]


def test_raw_mode_uses_values_directly(tmp_path: Path) -> None:
    """raw: 0 and 100 kept, above 100 unknown, 1..99 thresholded as value / 100."""
    pixels = np.array([[0, 100, 101, 255, 10, 90, 50]])
    cells = load_map(write_map(tmp_path, pixels, mode="raw")).cells
    assert cells.tolist() == [[FREE, OCCUPIED, UNKNOWN, UNKNOWN, FREE, OCCUPIED, UNKNOWN]]


def test_scale_mode_reads_as_trinary(tmp_path: Path) -> None:
    """scale: intermediate shades are reported unknown, as in trinary mode."""
    pixels = np.array([[0, 254, 205, 150, 120]])
    scale = load_map(write_map(tmp_path, pixels, mode="scale")).cells
    trinary = load_map(write_map(tmp_path, pixels, mode="trinary")).cells
    np.testing.assert_array_equal(scale, trinary)


def test_missing_yaml_is_reported(tmp_path: Path) -> None:
    """A YAML path that does not exist raises MapError naming it."""
    with pytest.raises(MapError, match="map YAML not found"):
        load_map(tmp_path / "nope.yaml")


def test_missing_image_is_reported(tmp_path: Path) -> None:
    """An image key naming a missing file raises MapError."""
    path = write_map(tmp_path, image="other.pgm")
    with pytest.raises(MapError, match=r"image 'other.pgm' not found"):
        load_map(path)


def test_truncated_binary_pgm_is_reported(tmp_path: Path) -> None:
    """A P5 raster shorter than width*height raises MapError."""
    image = pgm_p5(np.full((3, 3), 254))[:-2]
    with pytest.raises(MapError, match="truncated"):
        load_map(write_map(tmp_path, image_bytes=image))


def test_truncated_sixteen_bit_pgm_is_reported(tmp_path: Path) -> None:
    """A 16-bit raster with an odd byte short raises MapError."""
    image = pgm_p5(np.full((2, 2), 1000), maxval=1000)[:-1]
    with pytest.raises(MapError, match="truncated"):
        load_map(write_map(tmp_path, image_bytes=image))


def test_truncated_ascii_pgm_is_reported(tmp_path: Path) -> None:
    """A P2 image with too few values raises MapError."""
    with pytest.raises(MapError, match="not enough image data"):
        load_map(write_map(tmp_path, image_bytes=b"P2\n2 2\n255\n1 2 3\n"))


def test_truncated_header_is_reported(tmp_path: Path) -> None:
    """A header that stops before maxval raises MapError."""
    with pytest.raises(MapError, match="damaged"):
        load_map(write_map(tmp_path, image_bytes=b"P5\n2 2\n"))


def test_bare_png_signature_is_reported(tmp_path: Path) -> None:
    """A file holding only a PNG signature raises MapError."""
    with pytest.raises(MapError, match="not an image format Pillow can read"):
        load_map(write_map(tmp_path, image_bytes=b"\x89PNG\r\n\x1a\n"))


def test_pixel_above_maxval_is_reported(tmp_path: Path) -> None:
    """A pixel larger than maxval raises MapError."""
    with pytest.raises(MapError, match="too large"):
        load_map(write_map(tmp_path, image_bytes=b"P2\n2 1\n100\n50 101\n"))


def test_zero_size_is_reported(tmp_path: Path) -> None:
    """A 0-wide image raises MapError."""
    with pytest.raises(MapError, match="not an image format"):
        load_map(write_map(tmp_path, image_bytes=b"P5\n0 2\n255\n"))


def test_missing_keys_are_listed(tmp_path: Path) -> None:
    """Every missing required key is named."""
    path = write_map(tmp_path, resolution=None, free_thresh=None)
    with pytest.raises(MapError, match="missing required map keys: resolution, free_thresh"):
        load_map(path)


@pytest.mark.parametrize(
    ("value", "message"),
    [("fine", "must be a number"), (".nan", "must be finite"), (-0.05, "must be > 0")],
)
def test_bad_resolution_is_reported(tmp_path: Path, value: object, message: str) -> None:
    """Non-numeric, NaN and negative resolutions raise MapError."""
    path = write_map(tmp_path)
    text = path.read_text().replace("resolution: 0.1", f"resolution: {value}")
    path.write_text(text)
    with pytest.raises(MapError, match=message):
        load_map(path)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"occupied_thresh": 1.5}, r"'occupied_thresh' must be in \[0, 1\]"),
        ({"free_thresh": -0.1}, r"'free_thresh' must be in \[0, 1\]"),
        ({"free_thresh": 0.7}, "must be < occupied_thresh"),
        ({"free_thresh": 0.65}, "must be < occupied_thresh"),
    ],
)
def test_bad_thresholds_are_reported(
    tmp_path: Path, overrides: dict[str, Any], message: str
) -> None:
    """Thresholds outside [0, 1] or free >= occupied raise MapError."""
    with pytest.raises(MapError, match=message):
        load_map(write_map(tmp_path, **overrides))


def test_rotated_origin_is_rejected(tmp_path: Path) -> None:
    """A non-zero origin yaw raises MapError explaining it is unsupported."""
    with pytest.raises(MapError, match=r"yaw 0\.5 rad is not supported"):
        load_map(write_map(tmp_path, origin=[0.0, 0.0, 0.5]))


def test_short_origin_is_rejected(tmp_path: Path) -> None:
    """An origin without yaw raises MapError."""
    with pytest.raises(MapError, match=r"'origin' must be a list \[x, y, yaw\]"):
        load_map(write_map(tmp_path, origin=[0.0, 0.0]))


def test_unknown_mode_is_rejected(tmp_path: Path) -> None:
    """A mode other than trinary/scale/raw raises MapError."""
    with pytest.raises(MapError, match="'mode' must be one of"):
        load_map(write_map(tmp_path, mode="fancy"))


def test_bad_negate_is_rejected(tmp_path: Path) -> None:
    """negate must be 0 or 1."""
    with pytest.raises(MapError, match="'negate' must be 0 or 1"):
        load_map(write_map(tmp_path, negate=2))


def test_yaml_that_is_not_a_mapping_is_rejected(tmp_path: Path) -> None:
    """A YAML list at top level raises MapError."""
    path = tmp_path / "map.yaml"
    path.write_text("- 1\n- 2\n")
    with pytest.raises(MapError, match="must be a mapping"):
        load_map(path)


def test_invalid_yaml_is_rejected(tmp_path: Path) -> None:
    """Unparseable YAML raises MapError."""
    path = tmp_path / "map.yaml"
    path.write_text("image: [unclosed\n")
    with pytest.raises(MapError, match="not valid YAML"):
        load_map(path)


def test_yaml_that_is_not_utf8_is_rejected(tmp_path: Path) -> None:
    """A map YAML of binary bytes raises MapError, not UnicodeDecodeError."""
    path = tmp_path / "map.yaml"
    path.write_bytes(b"\xff\xfe\x00image: map.pgm\n")
    with pytest.raises(MapError, match="not UTF-8"):
        load_map(path)


def test_map_error_is_a_sim_error() -> None:
    """MapError derives from the package root GridMapError."""
    assert issubclass(MapError, GridMapError)


def small_map(rows: list[list[int]]) -> OccupancyMap:
    """An OccupancyMap at 1 m per cell from rows given with row 0 at the origin."""
    cells = np.array(rows, dtype=np.int8)
    geometry = GridGeometry(width=cells.shape[1], height=cells.shape[0], resolution_m=1.0)
    return OccupancyMap(geometry=geometry, cells=cells)


def test_cells_are_read_only_copies() -> None:
    """The stored array is read-only and independent of the caller's array."""
    source = np.zeros((2, 2), dtype=np.int8)
    occupancy = OccupancyMap(
        geometry=GridGeometry(width=2, height=2, resolution_m=1.0), cells=source
    )
    source[0, 0] = OCCUPIED
    assert occupancy.cells[0, 0] == FREE
    with pytest.raises(ValueError, match="read-only"):
        occupancy.cells[0, 0] = OCCUPIED


def test_maps_compare_by_geometry_and_cells() -> None:
    """Equal grids are equal and hash alike; a changed cell makes them differ."""
    a, b = small_map([[0, 100]]), small_map([[0, 100]])
    assert a == b
    assert hash(a) == hash(b)
    assert a != small_map([[0, -1]])


def test_cells_dtype_is_validated() -> None:
    """A non-int8 array raises MapError."""
    with pytest.raises(MapError, match="dtype int8"):
        OccupancyMap(
            geometry=GridGeometry(width=2, height=2, resolution_m=1.0),
            cells=np.zeros((2, 2), dtype=np.int64),
        )


def test_cells_shape_is_validated() -> None:
    """An array whose shape differs from (height, width) raises MapError."""
    with pytest.raises(MapError, match="does not match geometry"):
        OccupancyMap(
            geometry=GridGeometry(width=3, height=2, resolution_m=1.0),
            cells=np.zeros((3, 2), dtype=np.int8),
        )


def test_cells_values_are_validated() -> None:
    """A value outside {-1, 0, 100} raises MapError naming the cell."""
    with pytest.raises(MapError, match=r"cell \(ix=1, iy=0\) has value 50"):
        small_map([[0, 50]])


def test_is_free_reads_the_cell_under_a_point() -> None:
    """is_free is True on free cells only, False on walls, unknown and off the grid."""
    occupancy = small_map([[FREE, OCCUPIED, UNKNOWN]])
    assert occupancy.is_free(0.5, 0.5)
    assert not occupancy.is_free(1.5, 0.5)
    assert not occupancy.is_free(2.5, 0.5)
    assert not occupancy.is_free(-0.5, 0.5)
    assert not occupancy.is_free(float("nan"), 0.5)


def test_reachable_free_keeps_the_start_component() -> None:
    """Only free cells connected to a start cell are reachable; diagonals connect."""
    occupancy = small_map(
        [
            [0, 100, 0, 0],
            [100, 0, 100, 100],
            [100, 100, 100, 0],
        ]
    )
    reachable = reachable_free(occupancy, [(0, 0)])
    assert reachable.tolist() == [
        [True, False, True, True],
        [False, True, False, False],
        [False, False, False, False],
    ]


def test_reachable_free_rejects_a_blocked_start() -> None:
    """A start cell on a wall raises MapError."""
    with pytest.raises(MapError, match="is not free"):
        reachable_free(small_map([[0, 100]]), [(1, 0)])


def shared_yamls() -> list[Path]:
    """Every map YAML in the repository's test data folder."""
    return sorted(SHARED_MAPS.glob("**/*.yaml"))


@pytest.mark.parametrize("path", shared_yamls(), ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_every_shared_map_loads(path: Path) -> None:
    """Each shared map loads and has both free and occupied cells."""
    occupancy = load_map(path)
    assert occupancy.free_count > 0
    assert np.count_nonzero(occupancy.cells == OCCUPIED) > 0


def test_shared_maps_folder_present() -> None:
    """The test map folder holds maps (otherwise the parametrised test above is empty)."""
    assert shared_yamls()


def test_built_in_worlds_are_listed() -> None:
    """The shipped worlds include the required ones and the default."""
    names = world_names()
    assert set(BUILT_IN) <= set(names)
    assert DEFAULT_WORLD in names


@pytest.mark.parametrize("name", BUILT_IN)
def test_built_in_world_loads_with_provenance(name: str) -> None:
    """Each built-in world loads and ships a PROVENANCE.md."""
    occupancy = load_world(name)
    assert occupancy.free_count > 0
    provenance = Path(__file__).resolve().parents[2] / "sims" / "worlds" / name / "PROVENANCE.md"
    assert "Licence" in provenance.read_text(encoding="utf-8")


def test_built_in_world_matches_the_shared_map() -> None:
    """The packaged default world is the same grid as its shared source."""
    source = SHARED_MAPS / "explore_bench" / f"{DEFAULT_WORLD}.yaml"
    assert load_world(DEFAULT_WORLD) == load_map(source)


def test_default_world_is_one_explorable_area() -> None:
    """Nearly all free cells of the default world form one 8-connected area."""
    occupancy = load_world(DEFAULT_WORLD)
    iy, ix = (int(v) for v in np.argwhere(occupancy.cells == FREE)[0])
    reachable = reachable_free(occupancy, [(ix, iy)])
    assert reachable.sum() >= 0.99 * occupancy.free_count
    assert reachable.sum() * occupancy.geometry.resolution_m**2 > 100.0


def test_load_world_accepts_a_yaml_path(tmp_path: Path) -> None:
    """A path to a YAML file is loaded like load_map."""
    path = write_map(tmp_path)
    assert load_world(str(path)).geometry.width == 3


def test_unknown_world_lists_the_built_in_names() -> None:
    """An unknown name raises MapError listing the built-in worlds."""
    with pytest.raises(MapError, match="room_with_corner"):
        load_world("atlantis")
