"""The shortest frontier that becomes a goal is a length, not a count of cells (issue 9)."""

from __future__ import annotations

import numpy as np
import pytest

from coordinator.coarse_iteration import CoarseIterationPlanner
from coordinator.errors import CoordinatorError
from coordinator.exact_iteration import ExactIterationPlanner
from coordinator.exploration import ExplorationConfig
from coordinator.frontiers import find_frontiers
from gridmap.planning import traversable
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry


@pytest.mark.parametrize(
    ("resolution_m", "cells"), [(0.1, 3), (0.05, 6), (0.03, 10), (0.2, 2), (1.0, 1)]
)
def test_the_default_is_30_cm_in_cells_of_the_map(resolution_m: float, cells: int) -> None:
    """0.3 m: the three cells of the 0.1 m maps, ten at 0.03 m (no float round-up to 11)."""
    assert ExplorationConfig().min_frontier_cells(resolution_m) == cells


@pytest.mark.parametrize("value", [-0.1, float("nan"), float("inf")])
def test_a_bad_length_is_refused(value: float) -> None:
    """A negative, NaN or infinite length is an error naming the field."""
    with pytest.raises(CoordinatorError, match="min_frontier_m must be a finite number >= 0"):
        ExplorationConfig(min_frontier_m=value)


def test_both_planners_drop_a_slit_and_keep_a_doorway_on_a_fine_map() -> None:
    """On a 0.03 m map a 9 cm gap in a wall (3 cells) is no goal; a 60 cm one is, for the
    coarse and the exact planner alike."""
    geo = GridGeometry(width=120, height=120, resolution_m=0.03)
    cells = np.full((120, 120), UNKNOWN, dtype=np.int8)
    cells[10:60, 10:110] = FREE
    cells[60, 10:110] = OCCUPIED  # the wall between the known room and unknown space
    cells[60, 30:33] = FREE  # a slit: 3 cells
    cells[60, 70:90] = FREE  # a doorway: 20 cells
    cells[9, 10:110] = OCCUPIED
    cells[10:60, [9, 110]] = OCCUPIED
    config = ExplorationConfig(robot_radius_m=0.05)
    assert CoarseIterationPlanner(geo, config).frontier_tracker.min_size_cells == 10
    passable = traversable(cells, geo, 0.05)
    kept = list(ExactIterationPlanner(geo, config)._find_frontiers(cells, passable))
    every = find_frontiers(cells, geo, passable, min_size_cells=1)
    assert len(every) == 2 and len(kept) == 1
    assert 2.1 < kept[0].centroid_xy[0] < 2.7  # the doorway's middle, x = 2.4 m
