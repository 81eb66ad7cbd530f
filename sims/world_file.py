"""World files: the YAML that names a map_server map and lists its elevated regions.

The format (docs/worlds.md)::

    description: "an office"          # optional
    map: office.yaml                  # a map_server YAML, relative to this file
    elevated:                         # a list, possibly empty
      - name: desk1                   # optional, unique (default region<i>)
        height_m: 0.75                # > 0, finite
        polygon: [[1.0, 1.0], [2.2, 1.0], [2.2, 1.6], [1.0, 1.6]]   # map frame, metres
    starts:                           # optional
      ugv: [[0.5, 0.5]]
      mav: [[0.5, 0.5]]

Unknown keys are errors (a misspelt key would otherwise be silently ignored).
"""

from __future__ import annotations

import json
import math
import posixpath
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Final

import yaml

from gridmap.map_server import parse_map
from sims.elevated_world import ElevatedRegion, ElevatedWorld, Point, StartPoses, WorldError

__all__ = ["Opener", "is_world_file", "load_world_file", "parse_world", "world_yaml"]

_TOP_KEYS: Final = ("map", "elevated", "starts", "description")
_REGION_KEYS: Final = ("name", "height_m", "polygon")
_START_KINDS: Final = ("ugv", "mav")

#: Opens a file named relative to the world file's folder: its bytes and a display name.
Opener = Callable[[str], tuple[bytes, str]]


def is_world_file(text: str) -> bool:
    """Whether a YAML document is a world file (has ``map`` and no map_server ``image``)."""
    try:
        doc: Any = yaml.safe_load(text)
    except yaml.YAMLError:
        return False
    return isinstance(doc, dict) and "map" in doc and "image" not in doc


def parse_world(text: str, opener: Opener, *, name: str) -> ElevatedWorld:
    """Parse a world file and the map it names.

    Args:
        text: the world YAML.
        opener: opens a path relative to the world file's folder (or absolute): bytes and a
            display name; raises MapError if there is no such file.
        name: the world's name in messages.

    Raises:
        WorldError: missing or unknown keys, bad values, a region outside the map, ...
        MapError: the map YAML or its image is missing or malformed.
    """
    try:
        doc: Any = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise WorldError(f"{name}: not valid YAML ({exc})") from exc
    if not isinstance(doc, dict):
        raise WorldError(
            f"{name}: a world file must be a mapping of keys, got {type(doc).__name__}"
        )
    unknown = sorted(str(k) for k in doc if k not in _TOP_KEYS)
    if unknown:
        raise WorldError(
            f"{name}: unknown keys {', '.join(unknown)}; allowed: {', '.join(_TOP_KEYS)}"
        )
    missing = [k for k in ("map", "elevated") if k not in doc]
    if missing:
        raise WorldError(f"{name}: missing required keys: {', '.join(missing)}")
    map_ref = doc["map"]
    if not isinstance(map_ref, str) or not map_ref:
        raise WorldError(f"{name}: 'map' must be the path of a map_server YAML, got {map_ref!r}")
    map_bytes, map_name = opener(map_ref)
    try:
        map_text = map_bytes.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise WorldError(f"{name}: map {map_name} is not UTF-8 text") from exc
    if is_world_file(map_text):
        raise WorldError(f"{name}: 'map' names another world file ({map_name}), not a map YAML")
    folder = posixpath.dirname(map_ref)

    def read_image(image: str) -> tuple[bytes, str]:
        return opener(image if posixpath.isabs(image) else posixpath.join(folder, image))

    floor = parse_map(map_text, read_image, name=map_name)
    regions = _regions(doc["elevated"], name)
    starts = _starts(doc.get("starts"), name)
    return ElevatedWorld(name=name, floor=floor, regions=regions, starts=starts)


def _regions(raw: Any, name: str) -> tuple[ElevatedRegion, ...]:
    if not isinstance(raw, list):
        raise WorldError(f"{name}: 'elevated' must be a list of regions, got {type(raw).__name__}")
    regions: list[ElevatedRegion] = []
    for i, item in enumerate(raw):
        where = f"{name}: elevated[{i}]"
        if not isinstance(item, dict):
            raise WorldError(f"{where} must be a mapping with height_m and polygon")
        unknown = sorted(str(k) for k in item if k not in _REGION_KEYS)
        if unknown:
            raise WorldError(
                f"{where}: unknown keys {', '.join(unknown)}; allowed: {', '.join(_REGION_KEYS)}"
            )
        missing = [k for k in ("height_m", "polygon") if k not in item]
        if missing:
            raise WorldError(f"{where}: missing required keys: {', '.join(missing)}")
        region_name = item.get("name", f"region{i}")
        if not isinstance(region_name, str):
            raise WorldError(f"{where}: 'name' must be a string, got {region_name!r}")
        height = _number(item["height_m"], f"{where}.height_m")
        polygon = _points(item["polygon"], f"{where}.polygon")
        try:
            regions.append(ElevatedRegion(name=region_name, polygon=polygon, height_m=height))
        except WorldError as exc:
            raise WorldError(f"{where}: {exc}") from exc
    return tuple(regions)


def _starts(raw: Any, name: str) -> StartPoses:
    if raw is None:
        return StartPoses()
    if not isinstance(raw, dict):
        raise WorldError(f"{name}: 'starts' must be a mapping with ugv and/or mav lists")
    unknown = sorted(str(k) for k in raw if k not in _START_KINDS)
    if unknown:
        raise WorldError(f"{name}: starts: unknown kinds {', '.join(unknown)}; use ugv, mav")
    return StartPoses(
        ugv=_points(raw.get("ugv", []), f"{name}: starts.ugv"),
        mav=_points(raw.get("mav", []), f"{name}: starts.mav"),
    )


def _points(raw: Any, where: str) -> tuple[Point, ...]:
    if not isinstance(raw, list):
        raise WorldError(f"{where} must be a list of [x, y] points, got {type(raw).__name__}")
    points: list[Point] = []
    for i, p in enumerate(raw):
        if not isinstance(p, list) or len(p) != 2:
            raise WorldError(f"{where}[{i}] must be a point [x, y] in metres, got {p!r}")
        points.append((_number(p[0], f"{where}[{i}][0]"), _number(p[1], f"{where}[{i}][1]")))
    return tuple(points)


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise WorldError(f"{where} must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise WorldError(f"{where} must be finite, got {number}")
    return number


def load_world_file(path: str | Path) -> ElevatedWorld:
    """Load a world file from disk; its map path is relative to the file's folder.

    Raises:
        WorldError: the file is missing or malformed (see :func:`parse_world`).
        MapError: the map it names is missing or malformed.
    """
    path = Path(path)
    if not path.is_file():
        raise WorldError(f"world file not found: {path}")

    def opener(relative: str) -> tuple[bytes, str]:
        target = Path(relative) if Path(relative).is_absolute() else path.parent / relative
        if not target.is_file():
            raise WorldError(f"{path}: {relative!r} not found (looked for {target})")
        return target.read_bytes(), str(target)

    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise WorldError(f"{path}: not UTF-8 text") from exc
    return parse_world(text, opener, name=str(path))


def world_yaml(
    *,
    map_ref: str,
    regions: Sequence[ElevatedRegion],
    starts: StartPoses | None = None,
    description: str | None = None,
) -> str:
    """A world file's text for the regions (one flow-style line per region)."""
    lines: list[str] = []
    if description:
        lines.append(f"description: {json.dumps(description)}")  # a JSON string is YAML
    lines.append(f"map: {map_ref}")
    lines.append("elevated:" if regions else "elevated: []")
    for r in regions:
        points = ", ".join(f"[{_fmt(x)}, {_fmt(y)}]" for x, y in r.polygon)
        lines.append(
            f"  - {{name: {json.dumps(r.name)}, height_m: {_fmt(r.height_m)}, polygon: [{points}]}}"
        )
    if starts is not None and (starts.ugv or starts.mav):
        lines.append("starts:")
        for kind, points_xy in (("ugv", starts.ugv), ("mav", starts.mav)):
            if points_xy:
                joined = ", ".join(f"[{_fmt(x)}, {_fmt(y)}]" for x, y in points_xy)
                lines.append(f"  {kind}: [{joined}]")
    return "\n".join(lines) + "\n"


def _fmt(value: float) -> str:
    return repr(float(value))
