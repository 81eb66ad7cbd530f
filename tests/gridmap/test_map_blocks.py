"""Map loading and checking in row blocks: the same grids and errors as the whole-grid code."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gridmap import map_server, occupancy
from gridmap.errors import MapError
from gridmap.map_server import load_map, save_map
from gridmap.occupancy import OccupancyMap
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry

VALUES = np.array([FREE, OCCUPIED, UNKNOWN], dtype=np.int8)


def random_map(width: int, height: int, seed: int) -> OccupancyMap:
    """A grid of random trinary cells."""
    rng = np.random.default_rng(seed)
    cells = VALUES[rng.integers(0, 3, size=(height, width))]
    return OccupancyMap(
        geometry=GridGeometry(width=width, height=height, resolution_m=0.05), cells=cells
    )


def test_look_up_in_blocks_equals_whole_index(monkeypatch: pytest.MonkeyPatch) -> None:
    """A table look-up in row blocks (a last block short) gives table[key] exactly."""
    monkeypatch.setattr(map_server, "_LOOKUP_PIXELS", 7 * 13)
    rng = np.random.default_rng(3)
    table = rng.integers(-128, 127, size=766, dtype=np.int8)
    key = rng.integers(0, 766, size=(50, 13), dtype=np.uint16)
    assert np.array_equal(map_server._look_up(table, key), table[key])


def test_round_trip_in_blocks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A saved map reads back identically when it is looked up in many row blocks."""
    monkeypatch.setattr(map_server, "_LOOKUP_PIXELS", 37)
    original = random_map(29, 41, seed=1)
    yaml_path, _ = save_map(original, tmp_path / "m")
    loaded = load_map(yaml_path)
    assert loaded == original and loaded.cells.flags.c_contiguous


def test_bad_cell_in_a_later_block_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    """A non-trinary cell in a block past the first is reported at its own (ix, iy)."""
    monkeypatch.setattr(occupancy, "_CHECK_CELLS", 20)
    cells = random_map(10, 9, seed=2).cells.copy()
    cells[7, 4] = 5
    cells[8, 1] = 7
    with pytest.raises(MapError, match=r"cell \(ix=4, iy=7\) has value 5"):
        OccupancyMap(geometry=GridGeometry(width=10, height=9, resolution_m=0.05), cells=cells)


def test_map_from_a_flipped_view_is_a_contiguous_copy() -> None:
    """A map built from a reversed view holds a C-contiguous, read-only copy of it."""
    source = random_map(6, 5, seed=4).cells.copy()
    built = OccupancyMap(
        geometry=GridGeometry(width=6, height=5, resolution_m=0.05), cells=source[::-1]
    )
    source[:] = FREE
    assert built.cells.flags.c_contiguous and not built.cells.flags.writeable
    assert np.array_equal(built.cells, random_map(6, 5, seed=4).cells[::-1])
