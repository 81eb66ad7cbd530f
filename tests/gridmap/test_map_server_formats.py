"""Tests for gridmap.map_server reading: image formats, modes, negate, colour, alpha, 16 bits."""

from __future__ import annotations

import io
import math
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from gridmap.errors import MapError
from gridmap.map_server import parse_map
from gridmap.occupancy import OccupancyMap
from protocol.grid import FREE, OCCUPIED, UNKNOWN

#: Short names for the hand-written grids: free, wall (occupied), unknown.
F, W, U = FREE, OCCUPIED, UNKNOWN
#: A 3 x 2 grey image (row 0 at the top) whose cells are written out by hand below.
GREY_3X2 = np.array([[0, 254, 205], [100, 10, 90]], dtype=np.uint8)


def encode(pixels: npt.NDArray[Any], fmt: str = "PNG") -> bytes:
    """Image bytes written by Pillow; the array's shape and dtype choose the image mode."""
    out = io.BytesIO()
    Image.fromarray(pixels).save(out, format=fmt)
    return out.getvalue()


def parse(image: bytes, **overrides: Any) -> OccupancyMap:
    """Parse a map_saver style YAML (keys replaced by overrides) naming an in-memory image."""
    doc: dict[str, Any] = {
        "image": "map.img",
        "resolution": 0.5,
        "origin": [0.0, 0.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    doc.update(overrides)
    return parse_map(yaml.safe_dump(doc), lambda name: (image, name), name="test.yaml")


def image_rows(occupancy: OccupancyMap) -> list[list[int]]:
    """The cells in image order (row 0 at the top), to compare with the image by eye."""
    return occupancy.cells[::-1].tolist()  # type: ignore[no-any-return]


def test_trinary_mode_by_hand() -> None:
    """trinary: p = (255 - v) / 255; occupied above 0.65, free below 0.196, else unknown."""
    # p: 1.0, 0.004, 0.196078 (just above free_thresh), 0.608, 0.961, 0.647 (just below 0.65)
    assert image_rows(parse(encode(GREY_3X2))) == [[W, F, U], [U, W, U]]


def test_negate_by_hand() -> None:
    """negate: 1 reads p = v / 255, so white is occupied and black free."""
    # p: 0.0, 0.996, 0.804, 0.392, 0.039, 0.353
    assert image_rows(parse(encode(GREY_3X2), negate=1)) == [[F, W, W], [U, F, U]]


def test_scale_mode_by_hand() -> None:
    """scale on an opaque image: thresholds as trinary, the in-between shades unknown."""
    assert image_rows(parse(encode(GREY_3X2), mode="scale")) == [[W, F, U], [U, W, U]]


def test_raw_mode_by_hand() -> None:
    """raw: 0 free, 100 occupied, over 100 unknown, 1..99 thresholded as v / 100."""
    assert image_rows(parse(encode(GREY_3X2), mode="raw")) == [[F, U, U], [W, F, W]]


def test_raw_mode_ignores_negate() -> None:
    """raw reads the pixel value itself, with or without negate (as Nav2 does)."""
    plain = parse(encode(GREY_3X2), mode="raw")
    assert parse(encode(GREY_3X2), mode="raw", negate=1) == plain


def test_pgm_png_bmp_tiff_load_identically() -> None:
    """The same pixels written by Pillow as PGM, PNG, BMP and TIFF give the same grid."""
    grids = [parse(encode(GREY_3X2, fmt)) for fmt in ("PPM", "PNG", "BMP", "TIFF")]
    assert all(grid == grids[0] for grid in grids)


def test_rgb_uses_the_mean_of_the_channels() -> None:
    """A colour pixel reads as the mean of R, G and B."""
    pixels = np.array([[[255, 0, 0], [0, 255, 255], [254, 254, 254], [60, 0, 0]]], np.uint8)
    # means 85, 170, 254, 20 -> p 0.667, 0.333, 0.004, 0.922
    assert image_rows(parse(encode(pixels))) == [[W, U, F, W]]


def test_rgba_trinary_averages_alpha_in() -> None:
    """trinary averages alpha as a fourth channel (ROS 1 and Nav2 "existing behaviour")."""
    pixels = np.array(
        [[[254, 254, 254, 255], [254, 254, 254, 0], [0, 0, 0, 255], [0, 0, 0, 0]]], np.uint8
    )
    # means 254.25, 190.5, 63.75, 0 -> p 0.003, 0.253, 0.75, 1.0
    assert image_rows(parse(encode(pixels))) == [[F, U, W, W]]


def test_scale_treats_any_transparency_as_unknown() -> None:
    """scale: a pixel that is not fully opaque is unknown, whatever its colour."""
    pixels = np.array(
        [[[254, 254, 254, 255], [254, 254, 254, 254], [0, 0, 0, 255], [0, 0, 0, 0]]], np.uint8
    )
    assert image_rows(parse(encode(pixels), mode="scale")) == [[F, U, W, U]]


def test_grey_alpha_counts_grey_as_three_channels() -> None:
    """LA trinary reads (3 L + A) / 4, as map_server sees LA expanded to RGBA."""
    pixels = np.array([[[254, 255], [254, 0], [0, 255], [205, 255]]], np.uint8)
    # means 254.25, 190.5, 63.75, 217.5: opaque map_saver grey (205) turns free here
    assert image_rows(parse(encode(pixels))) == [[F, U, W, F]]


def test_sixteen_bit_grey_uses_the_full_scale() -> None:
    """An I;16 image reads as v / 65535."""
    pixels = np.array([[0, 65535, 52000, 13000]], dtype=np.uint16)
    assert Image.open(io.BytesIO(encode(pixels))).mode == "I;16"
    # p: 1.0, 0.0, 0.207, 0.802
    assert image_rows(parse(encode(pixels))) == [[W, F, U, W]]


def test_sixteen_bit_raw_scales_to_eight_bits() -> None:
    """raw on a 16-bit image reads round(255 v / 65535) as the value."""
    pixels = np.array([[25700, 2570, 65535]], dtype=np.uint16)
    assert image_rows(parse(encode(pixels), mode="raw")) == [[W, F, U]]


def test_palette_image_reads_colours_not_indices() -> None:
    """A palette image is read through its palette: index 1 here is white, so free."""
    image = Image.new("P", (2, 1))
    image.putpalette([0, 0, 0, 255, 255, 255])
    image.putpixel((1, 0), 1)
    out = io.BytesIO()
    image.save(out, format="PNG")
    assert image_rows(parse(out.getvalue())) == [[W, F]]


def test_bilevel_image_reads_as_black_and_white() -> None:
    """A 1-bit image reads 0 as occupied and 1 as white, free."""
    pixels = np.array([[False, True]])
    assert image_rows(parse(encode(pixels))) == [[W, F]]


def test_jpeg_loads() -> None:
    """A JPEG map loads; its black and white halves survive the lossy coding."""
    pixels = np.zeros((16, 16), dtype=np.uint8)
    pixels[:, 8:] = 255
    rows = np.array(image_rows(parse(encode(pixels, "JPEG"))))
    assert (rows[:, :6] == W).all() and (rows[:, 10:] == F).all()


def test_floating_point_images_are_refused() -> None:
    """A 32-bit float TIFF is not a map image: MapError says to save 8 or 16 bits."""
    with pytest.raises(MapError, match="8 or 16 bits per sample"):
        parse(encode(np.zeros((2, 2), dtype=np.float32), "TIFF"))


# The oracle below re-implements, one pixel at a time, the published rules: the ROS wiki
# map_server page, sections "YAML format" and "Value Interpretation" (p = (255 - x) / 255,
# or x / 255 with negate; trinary thresholds strictly; scale: "any transparency will be
# interpreted as unknown"; raw: x itself), and the Nav2 map server documentation
# (docs.nav2.org configuration/packages/configuring-map-server.html) with its source
# (nav2_map_server map_io.cpp: colour mean, alpha averaged in trinary, raw without negate,
# 16-bit samples on 0..65535). Values between the thresholds are unknown in tandem grids.


def oracle_cell(
    sample: tuple[int, ...], *, has_alpha: bool, maxval: int, doc: dict[str, Any]
) -> int:
    """The tandem cell map_server's rules give one pixel (grey, grey+alpha, RGB or RGBA)."""
    colour = list(sample[:-1] if has_alpha else sample)
    if len(colour) == 1:
        colour *= 3  # map_server expands grey to three equal channels
    alpha = sample[-1] if has_alpha else None
    mode = doc["mode"]
    averaged = [*colour, alpha] if mode == "trinary" and alpha is not None else colour
    x = sum(averaged) / len(averaged)
    if mode == "raw":
        value = math.floor(x / maxval * 255 + 0.5)
        if value in (0, 100):
            return value
        if value > 100:
            return UNKNOWN
        p = value / 100
    else:
        if mode == "scale" and alpha is not None and alpha < 255:
            return UNKNOWN
        p = x / maxval if doc["negate"] else (maxval - x) / maxval
    if p > doc["occupied_thresh"]:
        return OCCUPIED
    if p < doc["free_thresh"]:
        return FREE
    return UNKNOWN


#: Pillow modes drawn by the property test: (numpy dtype, channels, has alpha, maxval).
KINDS = {
    "L": (np.uint8, 1, False, 255),
    "LA": (np.uint8, 2, True, 255),
    "RGB": (np.uint8, 3, False, 255),
    "RGBA": (np.uint8, 4, True, 255),
    "I;16": (np.uint16, 1, False, 65535),
}
#: Thresholds drawn anywhere in [0, 1], or exactly on a p value of an 8-bit image.
THRESHOLD = st.one_of(st.floats(0.0, 1.0), st.integers(0, 255).map(lambda k: k / 255))


@st.composite
def maps(draw: st.DrawFn) -> tuple[npt.NDArray[Any], str, dict[str, Any]]:
    """A small random image of a random kind, with random mode, negate and thresholds."""
    kind = draw(st.sampled_from(sorted(KINDS)))
    dtype, channels, _, maxval = KINDS[kind]
    height, width = draw(st.integers(1, 4)), draw(st.integers(1, 4))
    shape = (height, width) if channels == 1 else (height, width, channels)
    # Alpha and samples lean to the extremes, where the rules differ.
    sample = st.one_of(st.sampled_from([0, maxval, maxval - 1]), st.integers(0, maxval))
    values = draw(st.lists(sample, min_size=math.prod(shape), max_size=math.prod(shape)))
    free, occupied = sorted(draw(st.lists(THRESHOLD, min_size=2, max_size=2, unique=True)))
    doc = {
        "mode": draw(st.sampled_from(["trinary", "scale", "raw"])),
        "negate": draw(st.sampled_from([0, 1])),
        "occupied_thresh": occupied,
        "free_thresh": free,
    }
    return np.array(values, dtype=dtype).reshape(shape), kind, doc


@settings(max_examples=60, deadline=None)
@given(maps())
def test_cells_follow_the_published_rules(
    case: tuple[npt.NDArray[Any], str, dict[str, Any]],
) -> None:
    """Every pixel of any image kind, mode and thresholds reads as the rules oracle says."""
    pixels, kind, doc = case
    _, channels, has_alpha, maxval = KINDS[kind]
    samples = pixels.reshape(pixels.shape[0], pixels.shape[1], channels)
    expected = [
        [
            oracle_cell(tuple(int(c) for c in px), has_alpha=has_alpha, maxval=maxval, doc=doc)
            for px in row
        ]
        for row in samples
    ]
    assert image_rows(parse(encode(pixels), **doc)) == expected
