"""ROS map_server maps (YAML + image) read as trinary occupancy grids, and written back.

Images are decoded by Pillow, so any format it reads works (PGM, PNG, BMP, JPEG, TIFF, ...),
8 or 16 bits per sample, grey, palette or colour, with or without alpha. The YAML keys and
the pixel rules are those of ROS map_server (wiki ``map_server``, sections "YAML format" and
"Value Interpretation"; ROS 1 ``map_server/src/image_loader.cpp``; Nav2
``nav2_map_server/src/map_io.cpp`` ``loadMapFromFile``, its per-pixel loop from before the
2025 Eigen rewrite, navigation2 PR #5071, which changed grey to luminance, made the
thresholds inclusive and made transparency unknown in ``trinary`` too):

* ``x`` is the mean of the pixel's colour channels (a grey pixel is its grey value), on the
  image's own scale ``0..maxval`` (255, or 65535 for 16-bit images, as GraphicsMagick reads
  them in Nav2; Pillow rescales PGMs of other maxvals to one of these);
* ``p = (maxval - x) / maxval`` for ``negate: 0`` and ``p = x / maxval`` for ``negate: 1``;
* ``trinary`` (default): occupied if ``p > occupied_thresh``, free if ``p < free_thresh``,
  unknown otherwise. An alpha channel is averaged in as a fourth channel (255 = opaque), as
  ROS 1 and Nav2 both do (their comments: "to preserve existing behavior");
* ``scale``: any pixel that is not fully opaque is unknown (Nav2; the wiki: "any transparency
  will be interpreted as unknown"), the others are thresholded on the colour mean as in
  ``trinary``. ROS grades the cells between the thresholds (ROS 1: 1..99); tandem grids
  are trinary, so those cells are reported as unknown;
* ``raw``: ``v = round(255 * x / maxval)`` (no negation and no alpha, as Nav2 does) is the
  cell value; 0 and 100 are kept, 1..99 are thresholded as ``p = v / 100`` with the YAML
  thresholds and values above 100 are unknown.

Rotated maps (non-zero origin yaw) are rejected, never rotated: tandem grids are axis
aligned, and a yaw that is a multiple of 90 degrees is not exact in floating point.

Images of more than ``MAX_IMAGE_PIXELS`` pixels are refused from their header, before any
pixel is decoded.

``save_map`` writes ``PREFIX.yaml`` + ``PREFIX.pgm`` as map_saver does (free 254, occupied
0, unknown 205, ``occupied_thresh: 0.65``, ``free_thresh: 0.196``), which reads back
identically here and in map_server.
"""

from __future__ import annotations

import io
import math
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml
from PIL import Image, UnidentifiedImageError

from gridmap.errors import MapError
from gridmap.occupancy import OccupancyMap
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry

__all__ = ["MAX_IMAGE_PIXELS", "SAVE_FORMATS", "load_map", "parse_map", "save_map"]

#: Largest image read, in pixels (an 8192 x 8192 map: 410 m square at 5 cm). Decoding it
#: peaks near 1 GB for RGBA; it also stays under Pillow's DecompressionBombWarning
#: threshold (89.5 Mpx), so this limit, with its message, is the one a user meets.
MAX_IMAGE_PIXELS = 8192 * 8192
#: Image formats ``save_map`` writes: the lossless ones Nav2's map_saver recommends.
SAVE_FORMATS = ("pgm", "png", "bmp")

_REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
_MODES = ("trinary", "scale", "raw")
_OPAQUE = 255
# map_saver's pixel values and the thresholds it writes with them (ROS 1 map_saver.cpp; Nav2
# writes the same fixed thresholds for trinary maps).
_SAVED_FREE, _SAVED_OCCUPIED, _SAVED_UNKNOWN = 254, 0, 205
_SAVED_OCCUPIED_THRESH, _SAVED_FREE_THRESH = 0.65, 0.196
_PILLOW_FORMATS = {"pgm": "PPM", "png": "PNG", "bmp": "BMP"}
# What Pillow raises on a damaged file, besides the decompression-bomb guard.
_DECODE_ERRORS = (OSError, SyntaxError, ValueError, EOFError, struct.error)


@dataclass(frozen=True, slots=True)
class _Pixels:
    """An image reduced to what map_server reads: colour sums, alpha, sample scale."""

    colour_sum: npt.NDArray[np.integer[Any]]
    colours: int
    alpha: npt.NDArray[np.uint8] | None
    maxval: int


def load_map(yaml_path: str | Path) -> OccupancyMap:
    """Load a ROS map_server map.

    The YAML's ``image`` is relative to the YAML's folder unless it is an absolute path.

    Raises:
        MapError: missing or malformed YAML or image (see the module docstring for rules).
    """
    path = Path(yaml_path)
    if not path.is_file():
        raise MapError(f"map YAML not found: {path}")

    def read_image(image: str) -> tuple[bytes, str]:
        image_path = Path(image) if Path(image).is_absolute() else path.parent / image
        if image_path.is_dir():
            raise MapError(f"{path}: image {image!r} is a folder ({image_path}), not a file")
        if not image_path.is_file():
            raise MapError(f"{path}: image {image!r} not found (looked for {image_path})")
        try:
            return image_path.read_bytes(), str(image_path)
        except OSError as exc:
            raise MapError(f"{path}: cannot read image {image_path}: {exc.strerror}") from exc

    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise MapError(
            f"{path}: map YAML is not UTF-8 text ({exc.reason} at byte {exc.start})"
        ) from exc
    return parse_map(text, read_image, name=str(path))


def parse_map(
    text: str, read_image: Callable[[str], tuple[bytes, str]], *, name: str
) -> OccupancyMap:
    """Parse a map YAML and the image it names.

    Args:
        text: the YAML document.
        read_image: given the YAML's ``image`` value, returns the file's bytes and a name
            for error messages; raises MapError if there is no such file.
        name: the YAML's name in error messages.

    Raises:
        MapError: missing or malformed keys or image (see the module docstring for rules).
    """
    try:
        doc: Any = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise MapError(f"{name}: not valid YAML ({exc})") from exc
    if not isinstance(doc, dict):
        raise MapError(f"{name}: map YAML must be a mapping of keys, got {type(doc).__name__}")
    missing = [key for key in _REQUIRED_KEYS if key not in doc]
    if missing:
        raise MapError(f"{name}: missing required map keys: {', '.join(missing)}")
    image = doc["image"]
    if not isinstance(image, str) or not image:
        raise MapError(f"{name}: 'image' must be a non-empty file name, got {image!r}")
    resolution = _number(doc["resolution"], "resolution", name)
    if not resolution > 0:
        raise MapError(f"{name}: 'resolution' must be > 0 (metres per cell), got {resolution}")
    origin = doc["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise MapError(f"{name}: 'origin' must be a list [x, y, yaw], got {origin!r}")
    ox, oy, yaw = (_number(v, f"origin[{i}]", name) for i, v in enumerate(origin))
    if yaw != 0.0:
        raise MapError(
            f"{name}: origin yaw {yaw} rad is not supported; tandem maps are axis aligned, "
            "rotate the image and set yaw to 0"
        )
    negate = doc["negate"]
    if negate not in (0, 1) or isinstance(negate, float):
        raise MapError(f"{name}: 'negate' must be 0 or 1, got {negate!r}")
    occupied_thresh = _number(doc["occupied_thresh"], "occupied_thresh", name)
    free_thresh = _number(doc["free_thresh"], "free_thresh", name)
    for key, value in (("occupied_thresh", occupied_thresh), ("free_thresh", free_thresh)):
        if not 0.0 <= value <= 1.0:
            raise MapError(f"{name}: '{key}' must be in [0, 1], got {value}")
    if not free_thresh < occupied_thresh:
        raise MapError(
            f"{name}: free_thresh ({free_thresh}) must be < occupied_thresh ({occupied_thresh})"
        )
    mode = doc.get("mode", "trinary")
    if mode not in _MODES:
        raise MapError(f"{name}: 'mode' must be one of {', '.join(_MODES)}, got {mode!r}")
    data, image_name = read_image(image)
    pixels = _decode(data, name=image_name)
    cells = _cells(
        pixels, mode=mode, negate=bool(negate), occupied=occupied_thresh, free=free_thresh
    )
    height, width = cells.shape
    geometry = GridGeometry(
        width=width, height=height, resolution_m=resolution, origin_x_m=ox, origin_y_m=oy
    )
    # The image's top row is the map's far edge: flip so that row 0 touches the origin.
    # OccupancyMap copies the flipped view into a contiguous grid: one copy, not two.
    return OccupancyMap(geometry=geometry, cells=cells[::-1])


def save_map(
    occupancy: OccupancyMap, prefix: str | Path, *, image_format: str = "pgm"
) -> tuple[Path, Path]:
    """Write ``PREFIX.yaml`` and ``PREFIX.<image_format>`` as map_server's map_saver does.

    Free cells are 254, occupied 0 and unknown 205; the YAML names the image relative to
    itself and holds ``mode: trinary``, ``negate: 0``, ``occupied_thresh: 0.65`` and
    ``free_thresh: 0.196``, so map_server and ``load_map`` read the same grid back (the
    geometry's ``frame`` is not stored: map_server maps are in ``map``).

    Args:
        occupancy: the grid to save.
        prefix: path without extension; existing files are replaced.
        image_format: one of ``SAVE_FORMATS``.

    Returns:
        The paths of the YAML and of the image written.

    Raises:
        MapError: an unknown image format, or the files cannot be written.
    """
    fmt = image_format.lower()
    if fmt not in SAVE_FORMATS:
        raise MapError(
            f"image_format must be one of {', '.join(SAVE_FORMATS)}, got {image_format!r}"
        )
    base = Path(prefix)
    if base.name in ("", ".", ".."):
        raise MapError(f"map prefix must end in a file name such as 'maps/floor1', got {prefix!r}")
    image_path = base.with_name(f"{base.name}.{fmt}")
    yaml_path = base.with_name(f"{base.name}.yaml")
    cells = occupancy.cells
    pixels = np.full(cells.shape, _SAVED_UNKNOWN, dtype=np.uint8)
    pixels[cells == FREE] = _SAVED_FREE
    pixels[cells == OCCUPIED] = _SAVED_OCCUPIED
    geometry = occupancy.geometry
    doc = {
        "image": image_path.name,
        "mode": "trinary",
        "resolution": float(geometry.resolution_m),
        "origin": [float(geometry.origin_x_m), float(geometry.origin_y_m), 0.0],
        "negate": 0,
        "occupied_thresh": _SAVED_OCCUPIED_THRESH,
        "free_thresh": _SAVED_FREE_THRESH,
    }
    try:
        # Image row 0 is the far edge of the map (see parse_map).
        Image.fromarray(np.ascontiguousarray(pixels[::-1])).save(
            image_path, format=_PILLOW_FORMATS[fmt]
        )
        # Floats are written in their shortest exact form, so the geometry reads back equal.
        yaml_path.write_text(
            yaml.safe_dump(doc, sort_keys=False, default_flow_style=None), encoding="utf-8"
        )
    except OSError as exc:
        raise MapError(f"cannot write map {base}: {exc}") from exc
    return yaml_path, image_path


def _decode(data: bytes, *, name: str) -> _Pixels:
    """Decode an image with Pillow into colour sums and alpha, checking size first."""
    if not data:
        raise MapError(f"{name}: image file is empty (0 bytes)")
    try:
        image = Image.open(io.BytesIO(data))
    except UnidentifiedImageError as exc:
        raise MapError(
            f"{name}: not an image format Pillow can read (file starts {data[:8]!r}); "
            "use PGM, PNG, BMP, JPEG or TIFF"
        ) from exc
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as exc:
        raise MapError(
            f"{name}: image too large ({exc}); the limit is {MAX_IMAGE_PIXELS} pixels"
        ) from exc
    except _DECODE_ERRORS as exc:
        raise MapError(f"{name}: damaged image header, cannot decode it ({exc})") from exc
    with image:
        width, height = image.size
        if width <= 0 or height <= 0:
            raise MapError(f"{name}: image size must be > 0, got {width} x {height}")
        if width * height > MAX_IMAGE_PIXELS:
            raise MapError(
                f"{name}: image is {width} x {height} = {width * height} pixels, over the "
                f"limit of {MAX_IMAGE_PIXELS}; crop or downsample the map"
            )
        try:
            image.load()
            return _pixels(image, name=name)
        except MemoryError as exc:
            raise MapError(f"{name}: not enough memory to decode {width} x {height}") from exc
        except (Image.DecompressionBombError, Image.DecompressionBombWarning) as exc:
            raise MapError(f"{name}: image too large ({exc})") from exc
        except _DECODE_ERRORS as exc:
            raise MapError(f"{name}: damaged or truncated image, cannot decode it ({exc})") from exc


def _pixels(image: Image.Image, *, name: str) -> _Pixels:
    """Colour sums and alpha of a loaded image, colour resolved as map_server sees it."""
    mode = image.mode
    if mode in ("I;16", "I;16L", "I;16B", "I;16N") or (
        # Pillow opens 16-bit PGM (and PNG, in some versions) as 32-bit "I".
        mode == "I" and image.format in ("PPM", "PNG")
    ):
        grey16 = np.asarray(image)
        if mode == "I" and grey16.size and (grey16.min() < 0 or grey16.max() > 65535):
            raise MapError(f"{name}: 16-bit image has samples outside 0..65535")
        return _Pixels(colour_sum=grey16, colours=1, alpha=None, maxval=65535)
    if mode in ("I", "F"):
        raise MapError(
            f"{name}: {'32-bit integer' if mode == 'I' else 'floating-point'} pixels are not a "
            "map image; save the map with 8 or 16 bits per sample"
        )
    transparent = "transparency" in image.info
    if mode in ("1", "L") and not transparent:
        grey = np.asarray(image.convert("L") if mode == "1" else image)
        return _Pixels(colour_sum=grey, colours=1, alpha=None, maxval=255)
    if mode in ("L", "LA", "La"):
        grey_alpha = np.asarray(image.convert("LA"))
        return _Pixels(
            colour_sum=grey_alpha[..., 0], colours=1, alpha=grey_alpha[..., 1], maxval=255
        )
    has_alpha = transparent or mode in ("RGBA", "RGBa", "PA")
    try:
        rgb = np.asarray(image.convert("RGBA" if has_alpha else "RGB"))
    except ValueError as exc:
        raise MapError(f"{name}: cannot convert {mode} pixels to colour ({exc})") from exc
    return _Pixels(
        colour_sum=rgb[..., :3].sum(axis=2, dtype=np.uint16),
        colours=3,
        alpha=rgb[..., 3] if has_alpha else None,
        maxval=255,
    )


def _cells(
    pixels: _Pixels, *, mode: str, negate: bool, occupied: float, free: float
) -> npt.NDArray[np.int8]:
    """Apply the map_server value interpretation (module docstring) to decoded pixels."""
    key: npt.NDArray[np.integer[Any]] = pixels.colour_sum
    channels = pixels.colours
    if mode == "trinary" and pixels.alpha is not None:
        # Alpha is a fourth channel of the mean; a grey value stands for three equal channels.
        key = key.astype(np.uint16) * (3 // pixels.colours) + pixels.alpha
        channels = 4
    # Every possible key gets its cell once; the image is then one table look-up.
    mean = np.arange(channels * pixels.maxval + 1, dtype=np.float64) / channels
    if mode == "raw":
        value = np.floor(mean / pixels.maxval * 255.0 + 0.5)
        table = _threshold(value / 100.0, occupied, free)
        table[value == 0] = FREE
        table[value == 100] = OCCUPIED
        table[value > 100] = UNKNOWN
    else:
        p = mean / pixels.maxval if negate else (pixels.maxval - mean) / pixels.maxval
        table = _threshold(p, occupied, free)
    cells = _look_up(table, key)
    if mode == "scale" and pixels.alpha is not None:
        cells[pixels.alpha != _OPAQUE] = UNKNOWN
    return cells


#: Pixels looked up at once by :func:`_look_up`.
_LOOKUP_PIXELS = 1 << 18


def _look_up(
    table: npt.NDArray[np.int8], key: npt.NDArray[np.integer[Any]]
) -> npt.NDArray[np.int8]:
    """``table[key]`` in blocks of rows: numpy turns an index array into a platform-int one
    before indexing, 8 bytes a pixel, so the whole image at once was a 32 MB temporary at
    4 M pixels; a block's is 2 MB."""
    cells = np.empty(key.shape, dtype=np.int8)
    rows = max(1, _LOOKUP_PIXELS // max(1, key.shape[1]))
    for r0 in range(0, key.shape[0], rows):
        cells[r0 : r0 + rows] = table[key[r0 : r0 + rows]]
    return cells


def _threshold(
    p: npt.NDArray[np.float64], occupied_thresh: float, free_thresh: float
) -> npt.NDArray[np.int8]:
    cells = np.full(p.shape, UNKNOWN, dtype=np.int8)
    cells[p > occupied_thresh] = OCCUPIED
    cells[p < free_thresh] = FREE
    return cells


def _number(value: object, key: str, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MapError(f"{name}: '{key}' must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise MapError(f"{name}: '{key}' must be finite, got {value!r}")
    return number
