"""The driven path an agent keeps for its status: bounded, from its start, to its latest point."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from agents.driven_path import DrivenPath


@given(st.integers(min_value=2, max_value=64), st.integers(min_value=0, max_value=500))
def test_the_path_stays_bounded_and_keeps_its_start_and_latest_point(
    max_points: int, steps: int
) -> None:
    """However long the drive, at most max_points are kept, the start first, the last last."""
    driven = DrivenPath((-1.5, 2.0), max_points=max_points)
    for k in range(steps):
        driven.extend(np.array([[k, 0.0], [k + 0.5, 1.0]], dtype=np.float32))
    path = driven.array()
    assert path.shape[0] <= max_points and path.dtype == np.float32
    assert tuple(path[0]) == (-1.5, 2.0)
    if steps:
        assert tuple(path[-1]) == (steps - 0.5, 1.0)


def test_a_drive_that_starts_where_the_last_ended_adds_no_repeat() -> None:
    """Each report's path starts at the pose the previous one ended at: it is not doubled."""
    driven = DrivenPath((0.0, 0.0))
    driven.extend(np.array([[0.0, 0.0], [1.0, 0.0]], dtype=np.float32))
    driven.extend(np.array([[1.0, 0.0], [1.0, 1.0]], dtype=np.float32))
    assert driven.array().tolist() == [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
