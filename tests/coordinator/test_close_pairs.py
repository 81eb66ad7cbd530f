"""The goal pairs closer than C (§III-C.3) from the k-d tree equal the all-pairs rule."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from coordinator.allocation import AllocationProblem, Goal
from coordinator.allocation_terms import problem_terms

#: Goals on a lattice of quarter metres, so that many pairs lie exactly C = 1 m apart.
points = st.lists(
    st.tuples(st.integers(0, 12), st.integers(0, 12), st.booleans()), min_size=0, max_size=40
)


@settings(max_examples=80, deadline=None)
@given(points=points)
def test_close_pairs_are_the_same_layer_pairs_nearer_than_c(
    points: list[tuple[int, int, bool]],
) -> None:
    """close_pairs holds exactly the pairs i < j of one layer nearer than C, in (i, j) order."""
    goals = tuple(
        Goal(
            frontier_id=j,
            cell=(x, y),
            xy_m=(0.25 * x, 0.25 * y),
            kind="mav_passive" if mav else "ugv",
        )
        for j, (x, y, mav) in enumerate(points)
    )
    problem = AllocationProblem(
        robot_ids=("u",),
        kinds=("ugv",),
        goals=goals,
        costs_m=np.ones((1, len(goals))),
        min_separation_m=1.0,
    )
    expected = [
        (i, j)
        for i in range(len(goals))
        for j in range(i + 1, len(goals))
        if (goals[i].kind == "ugv") == (goals[j].kind == "ugv")
        and math.dist(goals[i].xy_m, goals[j].xy_m) < 1.0
    ]
    got = problem_terms(problem).close_pairs
    assert [tuple(int(v) for v in pair) for pair in got] == expected
