"""Tests for gridmap.map_server on files: image paths, damaged images, the size limit."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
import yaml
from PIL import Image

from gridmap import map_server
from gridmap.errors import MapError
from gridmap.map_server import load_map
from protocol.grid import FREE, OCCUPIED


def png(pixels: npt.NDArray[Any]) -> bytes:
    """PNG bytes written by Pillow."""
    out = io.BytesIO()
    Image.fromarray(pixels).save(out, format="PNG")
    return out.getvalue()


def write_map(folder: Path, image: str, image_bytes: bytes | None = None) -> Path:
    """map.yaml in folder naming image; writes image_bytes to folder/image when given."""
    if image_bytes is not None:
        (folder / image).write_bytes(image_bytes)
    doc = {
        "image": image,
        "resolution": 0.05,
        "origin": [0.0, 0.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    path = folder / "map.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def test_png_map_loads(tmp_path: Path) -> None:
    """A PNG image (the case the hand-written PGM parser refused) loads."""
    pixels = np.array([[0, 254]], dtype=np.uint8)
    cells = load_map(write_map(tmp_path, "map.png", png(pixels))).cells
    assert cells.tolist() == [[OCCUPIED, FREE]]


def test_one_pixel_image_is_valid(tmp_path: Path) -> None:
    """A 1 x 1 image is a valid 1-cell map."""
    occupancy = load_map(write_map(tmp_path, "map.png", png(np.full((1, 1), 254, np.uint8))))
    assert (occupancy.geometry.width, occupancy.geometry.height) == (1, 1)
    assert occupancy.cells.tolist() == [[FREE]]


def test_absolute_image_path_is_used_as_is(tmp_path: Path) -> None:
    """An absolute image path is read where it points, not under the YAML's folder."""
    elsewhere = tmp_path / "images"
    elsewhere.mkdir()
    image = elsewhere / "floor.png"
    image.write_bytes(png(np.array([[0]], dtype=np.uint8)))
    folder = tmp_path / "yaml"
    folder.mkdir()
    assert load_map(write_map(folder, str(image))).cells.tolist() == [[OCCUPIED]]


def test_relative_image_path_is_under_the_yaml_folder(tmp_path: Path) -> None:
    """A relative image path with a folder part is resolved from the YAML's folder."""
    (tmp_path / "img").mkdir()
    (tmp_path / "img" / "m.png").write_bytes(png(np.array([[254]], dtype=np.uint8)))
    assert load_map(write_map(tmp_path, "img/m.png")).cells.tolist() == [[FREE]]


def test_truncated_png_is_reported(tmp_path: Path) -> None:
    """A PNG cut in half raises MapError saying it is truncated."""
    data = png(np.random.default_rng(0).integers(0, 256, (40, 40), dtype=np.uint8))
    with pytest.raises(MapError, match="truncated"):
        load_map(write_map(tmp_path, "map.png", data[: len(data) // 2]))


def test_zero_byte_image_is_reported(tmp_path: Path) -> None:
    """An empty image file raises MapError saying it is empty."""
    with pytest.raises(MapError, match=r"image file is empty \(0 bytes\)"):
        load_map(write_map(tmp_path, "map.png", b""))


def test_non_image_bytes_are_reported(tmp_path: Path) -> None:
    """A text file named as the image raises MapError naming its first bytes."""
    with pytest.raises(MapError, match=r"not an image format Pillow can read.*b'image: m'"):
        load_map(write_map(tmp_path, "map.pgm", b"image: map.pgm\n"))


def test_image_that_is_a_folder_is_reported(tmp_path: Path) -> None:
    """A YAML whose image names a folder raises MapError saying so."""
    (tmp_path / "maps").mkdir()
    with pytest.raises(MapError, match="image 'maps' is a folder"):
        load_map(write_map(tmp_path, "maps"))


def test_image_over_the_pixel_limit_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An image with more pixels than MAX_IMAGE_PIXELS raises MapError giving its size."""
    monkeypatch.setattr(map_server, "MAX_IMAGE_PIXELS", 5)
    path = write_map(tmp_path, "map.png", png(np.zeros((2, 3), dtype=np.uint8)))
    with pytest.raises(MapError, match=r"3 x 2 = 6 pixels, over the limit of 5"):
        load_map(path)


def test_image_at_the_pixel_limit_loads(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An image of exactly MAX_IMAGE_PIXELS pixels loads."""
    monkeypatch.setattr(map_server, "MAX_IMAGE_PIXELS", 6)
    path = write_map(tmp_path, "map.png", png(np.zeros((2, 3), dtype=np.uint8)))
    assert load_map(path).geometry.size == 6


def test_size_is_checked_from_the_header(tmp_path: Path) -> None:
    """A 9000 x 9000 header with no raster is refused for its size, not as truncated."""
    with pytest.raises(MapError, match="9000 x 9000 = 81000000 pixels, over the limit"):
        load_map(write_map(tmp_path, "map.pgm", b"P5\n9000 9000\n255\n"))


def test_decompression_bomb_is_reported(tmp_path: Path) -> None:
    """A header Pillow itself refuses (10^10 pixels) raises MapError, not Pillow's error."""
    with pytest.raises(MapError, match="image too large"):
        load_map(write_map(tmp_path, "map.pgm", b"P5\n100000 100000\n255\n"))


def test_default_pixel_limit_is_an_8192_square() -> None:
    """The stated limit: 8192 x 8192 pixels, below Pillow's own bomb warning threshold."""
    assert map_server.MAX_IMAGE_PIXELS == 8192 * 8192
    assert Image.MAX_IMAGE_PIXELS is None or map_server.MAX_IMAGE_PIXELS < Image.MAX_IMAGE_PIXELS
