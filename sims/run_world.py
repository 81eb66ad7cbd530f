"""The world a run happens in: any map or world file, furnished on request, and its files.

Every vehicle of a run and the coordinator must see the same world. In one process they
share one :class:`~sims.elevated_world.ElevatedWorld`; one process per vehicle each load it
by name, and a world that exists only in memory (furnished by ``--furnish N``, or a world
file the coordinator's map reader does not take) is first written to the run's folder:
:func:`write_run_world` saves the world file and its floor map for the agents, and the UGV
floor truth as a map_server map for the coordinator (which only needs the grid and its
fingerprint).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gridmap.map_server import save_map
from sims.elevated_world import ElevatedWorld, WorldError
from sims.furnish import FurnishConfig, furnish
from sims.world_file import is_world_file, world_yaml
from sims.worlds import elevated_world_names, load_elevated_world, load_world

__all__ = ["RunWorldFiles", "build_world", "is_world_file_path", "write_run_world"]


def is_world_file_path(name_or_path: str) -> bool:
    """Whether ``name_or_path`` is a readable world file (not a map YAML, not a name)."""
    path = Path(name_or_path)
    if not path.is_file():
        return False
    try:
        return is_world_file(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError):
        return False


def build_world(
    name_or_path: str, *, furnish_n: int = 0, seed: int = 0, ugv_radius_m: float = 0.2
) -> ElevatedWorld:
    """The world of a built-in name (floor-only or elevated), a world file or a map YAML,
    with ``furnish_n`` more desks placed by :func:`sims.furnish.furnish` with
    ``numpy.random.default_rng(seed)`` (so every process that builds it gets the same one),
    keeping corridors open for a UGV of ``ugv_radius_m``.

    A floor-only map is a world without elevated regions (furnished when ``furnish_n`` > 0).

    Raises:
        MapError: an unknown name or a bad map or world file.
        FurnishError: ``furnish_n`` < 0, or the desks do not fit.
    """
    if name_or_path in elevated_world_names() or is_world_file_path(name_or_path):
        world = load_elevated_world(name_or_path)
    else:
        world = ElevatedWorld(name=name_or_path, floor=load_world(name_or_path), regions=())
    if furnish_n == 0:
        return world
    pieces = furnish(
        world.floor,
        furnish_n,
        np.random.default_rng(seed),
        config=FurnishConfig(ugv_radius_m=ugv_radius_m),
        existing=world.regions,
    )
    return ElevatedWorld(
        name=world.name, floor=world.floor, regions=world.regions + pieces, starts=world.starts
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class RunWorldFiles:
    """Where :func:`write_run_world` put a world: ``world`` (the world file, for agents)
    and ``ugv_map`` (the UGV floor truth as a map_server YAML, for the coordinator)."""

    world: Path
    ugv_map: Path


def write_run_world(world: ElevatedWorld, folder: Path) -> RunWorldFiles:
    """Write ``world`` under ``folder``: ``world.yaml`` with ``floor.yaml``/``.pgm`` beside it,
    and ``ugv.yaml``/``.pgm``; loading them gives the same grids back (map_server's format
    keeps the three cell values and the geometry exactly).

    Raises:
        MapError: the files cannot be written.
    """
    folder.mkdir(parents=True, exist_ok=True)
    floor_yaml, _ = save_map(world.floor, folder / "floor")
    ugv_yaml, _ = save_map(world.ugv_occupancy(), folder / "ugv")
    text = world_yaml(
        map_ref=floor_yaml.name,
        regions=world.regions,
        starts=world.starts,
        description=f"{world.name} as run",
    )
    world_path = folder / "world.yaml"
    try:
        world_path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise WorldError(f"cannot write {world_path}: {exc}") from exc
    return RunWorldFiles(world=world_path, ugv_map=ugv_yaml)
