"""The built-in worlds: ROS map_server maps shipped with tandem, each with its provenance."""

from __future__ import annotations

import importlib.resources
from importlib.resources.abc import Traversable
from pathlib import Path

from gridmap.errors import MapError
from gridmap.map_server import load_map, parse_map
from gridmap.occupancy import OccupancyMap

__all__ = ["DEFAULT_WORLD", "load_world", "world_names"]

DEFAULT_WORLD = "room_with_corner"


def world_names() -> list[str]:
    """Names of the built-in worlds, sorted."""
    root = _worlds_root()
    return sorted(
        entry.name
        for entry in root.iterdir()
        if entry.is_dir() and any(f.name.endswith(".yaml") for f in entry.iterdir())
    )


def load_world(name_or_yaml: str) -> OccupancyMap:
    """Load a built-in world by name, or else a map YAML by path.

    Raises:
        MapError: an unknown name (the message lists the built-in worlds) or a bad map.
    """
    names = world_names()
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
        return load_map(name_or_yaml)
    if Path(name_or_yaml).is_dir():
        raise MapError(f"world {name_or_yaml!r} is a folder: give the map YAML inside it")
    raise MapError(
        f"unknown world {name_or_yaml!r}: give a map YAML path or one of {', '.join(names)}"
    )


def _worlds_root() -> Traversable:
    return importlib.resources.files(__name__)
