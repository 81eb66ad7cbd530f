"""One step of dynamic tracking as a SATA problem: footprints, primitives and sensing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coordinator.tracking.dynamic import (
    CircularFov,
    PrimitiveSet,
    SquareFov,
    build_problem,
    chosen_ends,
)
from coordinator.tracking.errors import TrackingError


def test_square_and_circle_differ_at_the_corner() -> None:
    """The square's corner is inside the square and outside the inscribed circle."""
    pts = np.array([[2.0, 2.0], [2.0, 0.0], [2.1, 0.0]])
    assert SquareFov(half_side_m=2.0).contains(np.zeros(2), pts).tolist() == [True, True, False]
    assert CircularFov(radius_m=2.0).contains(np.zeros(2), pts).tolist() == [False, True, False]


def test_primitives_are_hover_then_headings() -> None:
    """Row 0 is hover; the others have length step_m at evenly spaced headings."""
    off = PrimitiveSet(step_m=3.0, headings=4).offsets()
    assert off.shape == (5, 2)
    assert np.allclose(off[0], 0.0)
    assert np.allclose(np.linalg.norm(off[1:], axis=1), 3.0)
    assert np.allclose(off[1:], [[3, 0], [0, 3], [-3, 0], [0, -3]], atol=1e-12)


def test_build_problem_sensing_matches_brute_force() -> None:
    """A primitive senses exactly the predicted targets within its footprint."""
    rng = np.random.default_rng(3)
    robots, targets = rng.uniform(0, 30, (4, 2)), rng.uniform(0, 30, (25, 2))
    prims = PrimitiveSet(step_m=4.0, headings=8)
    problem, ends = build_problem(robots, targets, prims, CircularFov(radius_m=6.0))
    for r in problem.robots:
        for m, p in enumerate(r.primitives):
            end = robots[r.robot_id] + prims.offsets()[m]
            assert np.allclose(ends[r.robot_id, m], end)
            want = [j for j in range(25) if math.dist(end, targets[j]) <= 6.0]
            assert sorted(p.targets) == want


def test_chosen_ends_are_the_end_points_of_the_chosen_primitives() -> None:
    """Each robot moves to the end of the primitive it chose, by build_problem's numbering."""
    robots = np.array([[0.0, 0.0], [10.0, 10.0]])
    prims = PrimitiveSet(step_m=1.0, headings=4)
    problem, ends = build_problem(robots, np.zeros((1, 2)), prims, SquareFov(half_side_m=1.0))
    chosen = {0: 1, 1: 5 + 2}  # robot 0 moves along +x, robot 1 along +y
    problem.validate_choice(chosen)
    assert np.allclose(chosen_ends(ends, chosen), [[1.0, 0.0], [10.0, 11.0]])


def test_chosen_ends_refuse_another_robots_primitive() -> None:
    """A choice naming another robot's primitive is a TrackingError."""
    _, ends = build_problem(
        np.zeros((2, 2)), np.zeros((1, 2)), PrimitiveSet(step_m=1.0), CircularFov(radius_m=1.0)
    )
    with pytest.raises(TrackingError, match="robot 1"):
        chosen_ends(ends, {0: 0, 1: 0})


def test_bad_footprints_and_primitives_are_tracking_errors() -> None:
    """Zero sizes and no headings are refused with a TrackingError naming the field."""
    with pytest.raises(TrackingError, match="half_side_m"):
        SquareFov(half_side_m=0.0)
    with pytest.raises(TrackingError, match="radius_m"):
        CircularFov(radius_m=-1.0)
    with pytest.raises(TrackingError, match="headings"):
        PrimitiveSet(step_m=1.0, headings=0)
