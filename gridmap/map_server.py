"""ROS map_server maps (YAML + PGM) read as trinary occupancy grids.

The YAML keys and the pixel-to-occupancy rule are those of ROS map_server (``map_server``
wiki, section "YAML format"; nav2_map_server ``loadMapFromFile``):

* ``p = (255 - v) / 255`` for ``negate: 0`` and ``p = v / 255`` for ``negate: 1`` (for other
  maxvals, ``v / maxval`` replaces ``v / 255``);
* ``trinary`` (default): occupied if ``p > occupied_thresh``, free if ``p < free_thresh``,
  unknown otherwise;
* ``scale``: ROS reports the cells between the two thresholds as 1..99; tandem grids are
  trinary, so those cells are reported as unknown, which makes ``scale`` read exactly like
  ``trinary`` (PGM has no alpha channel, the only other difference);
* ``raw``: the pixel value ``v`` (8-bit scale, no negation, as nav2 does) is the cell value;
  0 and 100 are kept, 1..99 are thresholded as ``p = v / 100`` with the YAML thresholds and
  values above 100 are unknown.

Rotated maps (non-zero origin yaw) are rejected: tandem grids are axis aligned.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml

from gridmap.errors import MapError
from gridmap.occupancy import OccupancyMap
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry

__all__ = ["load_map", "parse_map", "parse_pgm"]

_REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
_MODES = ("trinary", "scale", "raw")


def parse_pgm(data: bytes, *, name: str = "<pgm>") -> tuple[npt.NDArray[np.uint16], int]:
    """Parse a binary (P5, 8- or 16-bit) or ASCII (P2) PGM image.

    Args:
        data: the whole file.
        name: used in error messages.

    Returns:
        The pixels as ``(height, width)`` in image order (row 0 at the top) and the maxval.

    Raises:
        MapError: bad magic, malformed header, truncated data or pixels above maxval.
    """
    magic = data[:2]
    if magic not in (b"P5", b"P2"):
        raise MapError(
            f"{name}: bad magic {magic!r}; expected a PGM image starting with b'P5' or b'P2'"
        )
    pos = 2
    header: list[int] = []
    while len(header) < 3:
        pos = _skip_space_and_comments(data, pos)
        start = pos
        while pos < len(data) and data[pos : pos + 1].isdigit():
            pos += 1
        if start == pos:
            what = ("width", "height", "maxval")[len(header)]
            if pos >= len(data):
                raise MapError(f"{name}: truncated PGM header, missing {what}")
            raise MapError(
                f"{name}: PGM {what} must be a decimal integer, found {data[pos : pos + 10]!r}"
            )
        header.append(int(data[start:pos]))
    width, height, maxval = header
    if width <= 0 or height <= 0:
        raise MapError(f"{name}: PGM size must be > 0, got {width} x {height}")
    if not 0 < maxval < 65536:
        raise MapError(f"{name}: PGM maxval must be in 1..65535, got {maxval}")
    count = width * height
    if magic == b"P5":
        # Exactly one whitespace byte separates maxval from the raster (Netpbm PGM spec).
        if pos >= len(data) or not data[pos : pos + 1].isspace():
            raise MapError(f"{name}: truncated PGM, no raster after the header")
        pos += 1
        depth = 1 if maxval < 256 else 2
        available = (len(data) - pos) // depth
        if available < count:
            raise MapError(
                f"{name}: truncated PGM, {width} x {height} needs {count * depth} raster bytes, "
                f"found {len(data) - pos}"
            )
        dtype = np.dtype(np.uint8) if depth == 1 else np.dtype(">u2")
        pixels = np.frombuffer(data, dtype=dtype, count=count, offset=pos).astype(np.uint16)
    else:
        tokens = _strip_comments(data[pos:]).split()
        if len(tokens) < count:
            raise MapError(
                f"{name}: truncated PGM, {width} x {height} needs {count} values, "
                f"found {len(tokens)}"
            )
        try:
            values = np.array([int(t) for t in tokens[:count]], dtype=np.int64)
        except ValueError as exc:
            raise MapError(f"{name}: P2 PGM pixel values must be decimal integers") from exc
        pixels = values.astype(np.uint16)
        if (values < 0).any():
            raise MapError(f"{name}: P2 PGM pixel values must be >= 0")
    if int(pixels.max()) > maxval:
        raise MapError(f"{name}: PGM pixel value {int(pixels.max())} exceeds maxval {maxval}")
    return pixels.reshape(height, width), maxval


def load_map(yaml_path: str | Path) -> OccupancyMap:
    """Load a ROS map_server map; the YAML's ``image`` is relative to the YAML file.

    Raises:
        MapError: missing or malformed YAML or image (see the module docstring for rules).
    """
    path = Path(yaml_path)
    if not path.is_file():
        raise MapError(f"map YAML not found: {path}")

    def read_image(image: str) -> tuple[bytes, str]:
        image_path = path.parent / image
        if not image_path.is_file():
            raise MapError(f"{path}: image {image!r} not found (looked for {image_path})")
        return image_path.read_bytes(), str(image_path)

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
    pixels, maxval = parse_pgm(data, name=image_name)
    shade = pixels.astype(np.float64) / maxval
    if mode == "raw":
        raw = np.rint(shade * 255.0)
        p = raw / 100.0
        cells = _threshold(p, occupied_thresh, free_thresh)
        cells[raw == 0] = FREE
        cells[raw == 100] = OCCUPIED
        cells[raw > 100] = UNKNOWN
    else:
        p = shade if negate else 1.0 - shade
        cells = _threshold(p, occupied_thresh, free_thresh)
    height, width = cells.shape
    geometry = GridGeometry(
        width=width, height=height, resolution_m=resolution, origin_x_m=ox, origin_y_m=oy
    )
    # The image's top row is the map's far edge: flip so that row 0 touches the origin.
    return OccupancyMap(geometry=geometry, cells=np.ascontiguousarray(cells[::-1]))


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


def _skip_space_and_comments(data: bytes, pos: int) -> int:
    while pos < len(data):
        byte = data[pos : pos + 1]
        if byte.isspace():
            pos += 1
        elif byte == b"#":
            end = data.find(b"\n", pos)
            pos = len(data) if end < 0 else end + 1
        else:
            break
    return pos


def _strip_comments(body: bytes) -> bytes:
    return b"\n".join(line.split(b"#", 1)[0] for line in body.split(b"\n"))
