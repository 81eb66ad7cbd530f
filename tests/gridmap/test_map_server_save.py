"""Tests for gridmap.map_server.save_map: map_saver's files, read back identically."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from gridmap.errors import MapError
from gridmap.map_server import SAVE_FORMATS, load_map, save_map
from gridmap.occupancy import OccupancyMap
from protocol.grid import CELL_VALUES, FREE, OCCUPIED, UNKNOWN, GridGeometry
from sims.worlds import load_world, world_names


def small_map() -> OccupancyMap:
    """A 3 x 2 grid with every cell value, off-grid origin and an inexact resolution."""
    cells = np.array([[FREE, OCCUPIED, UNKNOWN], [UNKNOWN, FREE, OCCUPIED]], dtype=np.int8)
    geometry = GridGeometry(
        width=3, height=2, resolution_m=0.1 / 3, origin_x_m=-12.5, origin_y_m=3.25
    )
    return OccupancyMap(geometry=geometry, cells=cells)


@pytest.mark.parametrize("name", world_names())
def test_every_built_in_world_round_trips(tmp_path: Path, name: str) -> None:
    """A built-in world written by save_map loads back equal to itself."""
    world = load_world(name)
    yaml_path, _ = save_map(world, tmp_path / name)
    assert load_map(yaml_path) == world


@pytest.mark.parametrize("image_format", SAVE_FORMATS)
def test_every_save_format_round_trips(tmp_path: Path, image_format: str) -> None:
    """PGM, PNG and BMP files written by save_map load back to the same grid."""
    yaml_path, image_path = save_map(small_map(), tmp_path / "m", image_format=image_format)
    assert image_path == tmp_path / f"m.{image_format}"
    assert load_map(yaml_path) == small_map()


def test_yaml_is_what_map_saver_writes(tmp_path: Path) -> None:
    """The YAML holds map_saver's keys and fixed thresholds, naming the image relatively."""
    yaml_path, _ = save_map(small_map(), tmp_path / "floor1")
    assert yaml_path == tmp_path / "floor1.yaml"
    assert yaml.safe_load(yaml_path.read_text(encoding="utf-8")) == {
        "image": "floor1.pgm",
        "mode": "trinary",
        "resolution": 0.1 / 3,
        "origin": [-12.5, 3.25, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }


def test_pixels_are_map_saver_shades(tmp_path: Path) -> None:
    """Free is 254, occupied 0 and unknown 205 in an 8-bit P5 PGM, far edge on top."""
    _, image_path = save_map(small_map(), tmp_path / "m")
    assert image_path.read_bytes().startswith(b"P5\n3 2\n255\n")
    with Image.open(image_path) as image:
        assert image.mode == "L"
        assert np.asarray(image).tolist() == [[205, 254, 0], [254, 0, 205]]


def test_map_saver_shades_read_as_map_server_reads_them() -> None:
    """With 0.65 / 0.196, map_server's p of 254, 0 and 205 is free, occupied and unknown."""
    # ROS wiki "Value Interpretation", trinary: p = (255 - x) / 255, strict thresholds; the
    # inclusive thresholds of Nav2 after 2025 give the same answer for these three shades.
    p = {shade: (255 - shade) / 255 for shade in (254, 0, 205)}
    assert p[254] < 0.196 and p[0] > 0.65 and 0.196 < p[205] < 0.65


def test_prefix_with_a_dot_keeps_its_name(tmp_path: Path) -> None:
    """A prefix such as floor.v2 gains extensions instead of losing its last part."""
    yaml_path, image_path = save_map(small_map(), tmp_path / "floor.v2", image_format="png")
    assert (yaml_path.name, image_path.name) == ("floor.v2.yaml", "floor.v2.png")


def test_unknown_format_is_rejected(tmp_path: Path) -> None:
    """A lossy or unknown image format raises MapError naming the choices."""
    with pytest.raises(MapError, match="image_format must be one of pgm, png, bmp"):
        save_map(small_map(), tmp_path / "m", image_format="jpeg")


def test_unwritable_prefix_is_reported(tmp_path: Path) -> None:
    """A prefix inside a missing folder raises MapError, not OSError."""
    with pytest.raises(MapError, match="cannot write map"):
        save_map(small_map(), tmp_path / "missing" / "m")


@settings(max_examples=40, deadline=None)
@given(
    st.integers(1, 6).flatmap(
        lambda w: st.integers(1, 6).flatmap(
            lambda h: st.lists(st.sampled_from(CELL_VALUES), min_size=w * h, max_size=w * h).map(
                lambda values: np.array(values, dtype=np.int8).reshape(h, w)
            )
        )
    ),
    st.floats(1e-4, 10.0),
    st.floats(-1e4, 1e4),
    st.sampled_from(SAVE_FORMATS),
)
def test_any_grid_round_trips(
    cells: npt.NDArray[np.int8], resolution_m: float, origin_m: float, image_format: str
) -> None:
    """save_map then load_map is the identity for any trinary grid and geometry."""
    height, width = cells.shape
    geometry = GridGeometry(
        width=width, height=height, resolution_m=resolution_m, origin_x_m=origin_m, origin_y_m=0.0
    )
    occupancy = OccupancyMap(geometry=geometry, cells=cells)
    with tempfile.TemporaryDirectory() as folder:
        yaml_path, _ = save_map(occupancy, Path(folder) / "m", image_format=image_format)
        assert load_map(yaml_path) == occupancy
