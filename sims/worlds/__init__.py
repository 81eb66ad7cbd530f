"""The built-in worlds: ROS map_server maps shipped with tandem, each with its provenance.

A folder holding a ``world.yaml`` is a world with an elevated layer (a world file,
docs/worlds.md, beside the map it names): :func:`elevated_world_names` lists those and
:func:`load_elevated_world` loads them; :func:`world_names` lists the floor-only worlds, as
before. :func:`load_world` loads either kind and returns the floor truth for UGVs (for an
elevated world, its surfaces are obstacles).
"""

from __future__ import annotations

import importlib.resources
from importlib.resources.abc import Traversable
from pathlib import Path

from gridmap.errors import MapError
from gridmap.map_server import load_map, parse_map
from gridmap.occupancy import OccupancyMap
from sims.elevated_world import ElevatedWorld
from sims.world_file import is_world_file, load_world_file, parse_world

__all__ = [
    "DEFAULT_WORLD",
    "DEMO_WORLD",
    "WORLD_FILE",
    "elevated_world_names",
    "load_elevated_world",
    "load_world",
    "world_names",
]

DEFAULT_WORLD = "room_with_corner"
#: The quick start's world: ``room_with_corner`` furnished with desks, for UGVs and MAVs.
DEMO_WORLD = "office_desks"
#: The file name that makes a built-in world's folder a world with an elevated layer.
WORLD_FILE = "world.yaml"


def world_names() -> list[str]:
    """Names of the built-in floor-only worlds (map_server maps), sorted."""
    root = _worlds_root()
    return sorted(
        entry.name
        for entry in root.iterdir()
        if entry.is_dir()
        and any(f.name.endswith(".yaml") for f in entry.iterdir())
        and not entry.joinpath(WORLD_FILE).is_file()
    )


def elevated_world_names() -> list[str]:
    """Names of the built-in worlds with an elevated layer, sorted."""
    root = _worlds_root()
    return sorted(
        entry.name
        for entry in root.iterdir()
        if entry.is_dir() and entry.joinpath(WORLD_FILE).is_file()
    )


def load_elevated_world(name_or_path: str) -> ElevatedWorld:
    """Load a built-in world with an elevated layer by name, or else a world file by path.

    Raises:
        MapError: an unknown name (the message lists the built-in worlds with an elevated
            layer); sims.elevated_world.WorldError (a MapError) for a bad world file.
    """
    names = elevated_world_names()
    if name_or_path in names:
        folder = _worlds_root().joinpath(name_or_path)

        def opener(relative: str) -> tuple[bytes, str]:
            entry: Traversable = folder
            for part in relative.split("/"):
                if part in ("", ".", ".."):
                    raise MapError(
                        f"built-in world {name_or_path!r}: {relative!r} must name a "
                        "file beside its world.yaml"
                    )
                entry = entry.joinpath(part)
            if not entry.is_file():
                raise MapError(f"built-in world {name_or_path!r}: {relative!r} not found")
            return entry.read_bytes(), f"{name_or_path}/{relative}"

        text = folder.joinpath(WORLD_FILE).read_text(encoding="utf-8")
        return parse_world(text, opener, name=name_or_path)
    if Path(name_or_path).is_file():
        return load_world_file(name_or_path)
    raise MapError(
        f"unknown world {name_or_path!r}: give a world file path or one of {', '.join(names)}"
    )


def load_world(name_or_yaml: str) -> OccupancyMap:
    """Load a built-in world by name, or else a map YAML (or world file) by path.

    For a world with an elevated layer this is its floor truth for UGVs
    (:meth:`~sims.elevated_world.ElevatedWorld.ugv_occupancy`).

    Raises:
        MapError: an unknown name (the message lists the built-in worlds) or a bad map.
    """
    names = world_names()
    if name_or_yaml in elevated_world_names():
        return load_elevated_world(name_or_yaml).ugv_occupancy()
    if name_or_yaml in names:
        folder = _worlds_root().joinpath(name_or_yaml)
        yamls = sorted(
            (f for f in folder.iterdir() if f.name.endswith(".yaml")), key=lambda f: f.name
        )
        if len(yamls) != 1:
            raise MapError(f"built-in world {name_or_yaml!r} must hold exactly one YAML file")

        def read_image(image: str) -> tuple[bytes, str]:
            entry: Traversable = folder.joinpath(image)
            if not entry.is_file():
                raise MapError(f"built-in world {name_or_yaml!r}: image {image!r} not found")
            return entry.read_bytes(), f"{name_or_yaml}/{image}"

        text = yamls[0].read_text(encoding="utf-8")
        return parse_map(text, read_image, name=f"{name_or_yaml}/{yamls[0].name}")
    if name_or_yaml.endswith((".yaml", ".yml")) or Path(name_or_yaml).is_file():
        if _is_world_path(name_or_yaml):
            return load_world_file(name_or_yaml).ugv_occupancy()
        return load_map(name_or_yaml)
    if Path(name_or_yaml).is_dir():
        raise MapError(f"world {name_or_yaml!r} is a folder: give the map YAML inside it")
    every = ", ".join(sorted([*names, *elevated_world_names()]))
    raise MapError(f"unknown world {name_or_yaml!r}: give a map YAML path or one of {every}")


def _is_world_path(path: str) -> bool:
    """Whether a file is a world file rather than a map YAML (unreadable: let load_map say)."""
    try:
        return is_world_file(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError):
        return False


def _worlds_root() -> Traversable:
    return importlib.resources.files(__name__)
