"""World fingerprints: equal maps agree, any change to geometry or cells tells them apart."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gridmap.errors import MapMismatchError
from gridmap.fingerprint import FINGERPRINT_HEX, grid_fingerprint, map_fingerprint
from gridmap.occupancy import OccupancyMap
from protocol.grid import GridGeometry
from protocol.messages import AgentStatus

GEO = GridGeometry(width=4, height=3, resolution_m=0.5, origin_x_m=-1.0)
CELLS = np.array([[0, 0, 100, -1], [0, 0, 0, -1], [100, 100, 0, 0]], dtype=np.int8)


def test_equal_maps_have_equal_fingerprints() -> None:
    """Two loads of one map (copies) give one fingerprint of FINGERPRINT_HEX hex digits,
    which an AgentStatus accepts as its world_id."""
    a = map_fingerprint(OccupancyMap(geometry=GEO, cells=CELLS.copy()))
    b = grid_fingerprint(dataclasses.replace(GEO), CELLS.reshape(-1).copy())
    assert a == b and len(a) == FINGERPRINT_HEX and int(a, 16) >= 0
    AgentStatus(
        agent_id="u1", kind="ugv", state="ready", epoch=1, stamp_s=0, x_m=0, y_m=0, world_id=a
    )


@pytest.mark.parametrize(
    "change",
    [
        {"resolution_m": 0.25},
        {"origin_x_m": -1.05},
        {"origin_y_m": 1e-9},
        {"frame": "odom"},
        {"width": 3, "height": 4},
    ],
)
def test_another_geometry_changes_the_fingerprint(change: dict[str, object]) -> None:
    """The same cells on another grid (size, resolution, origin, frame) are another world."""
    other = dataclasses.replace(GEO, **change)  # type: ignore[arg-type]
    assert grid_fingerprint(other, CELLS) != grid_fingerprint(GEO, CELLS)


def test_one_cell_changes_the_fingerprint() -> None:
    """One wall cell more is another world."""
    edited = CELLS.copy()
    edited[1, 1] = 100
    assert grid_fingerprint(GEO, edited) != grid_fingerprint(GEO, CELLS)


def test_cells_of_another_size_are_refused() -> None:
    """Cells that do not fill the grid are a mismatch, not a fingerprint."""
    with pytest.raises(MapMismatchError, match="do not fill"):
        grid_fingerprint(GEO, CELLS[:2])
