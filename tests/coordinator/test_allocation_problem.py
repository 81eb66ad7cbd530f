"""AllocationProblem refuses inconsistent input with a specific message; the registry."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from coordinator.allocation import (
    ALLOCATORS,
    AllocationError,
    AllocationProblem,
    Goal,
    NearestAllocator,
    make_allocator,
)


def _goals(*kinds: str) -> tuple[Goal, ...]:
    return tuple(
        Goal(frontier_id=j, cell=(j, 0), xy_m=(float(j), 0.0), kind=k) for j, k in enumerate(kinds)
    )


def _problem(**overrides: Any) -> AllocationProblem:
    fields: dict[str, Any] = {
        "robot_ids": ("u", "m"),
        "kinds": ("ugv", "mav"),
        "goals": _goals("ugv", "mav_passive"),
        "costs_m": np.array([[1.0, np.inf], [np.inf, 2.0]]),
        "mav_states": (None, "passive"),
        "follows": (None, "u"),
    }
    fields.update(overrides)
    return AllocationProblem(**fields)


def test_a_consistent_problem_is_accepted() -> None:
    """The base case of the table below is valid."""
    assert _problem().has_mavs


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"costs_m": np.array([[np.nan, 1.0], [1.0, 1.0]])}, "never NaN"),
        ({"costs_m": np.array([[-1.0, 1.0], [1.0, 1.0]])}, "never NaN"),
        ({"costs_m": np.ones((2, 3))}, r"costs_m must have shape \(2, 2\)"),
        ({"kinds": ("ugv",)}, "one kind per robot"),
        ({"kinds": ("ugv", "boat")}, r"kinds\[1\] must be one of \('ugv', 'mav'\), got 'boat'"),
        ({"robot_ids": ("u", "u")}, "robot_ids must be unique"),
        ({"follows": (None, "ghost")}, "MAV 'm' follows 'ghost', which is not a UGV"),
        ({"follows": ("m", "u")}, "UGV 'u' must have mav_state None and follows None"),
        ({"follows": (None, None)}, r"passive MAV 'm' must follow a UGV: set follows\[1\]"),
        ({"follows": (None,)}, r"follows must give one entry per robot \(2\), got 1"),
        ({"mav_states": (None, "asleep")}, r"mav_states\[1\] of MAV 'm' must be one of"),
        ({"mav_states": (None, "active")}, "rendezvous_m must be given when a MAV is active"),
        ({"utility": np.ones(3)}, r"utility must have shape \(2,\)"),
        ({"utility": np.array([1.0, np.nan])}, "utility must be finite and >= 0"),
        ({"ff_visible": np.zeros((2, 2))}, "ff_visible must be a bool array of shape"),
        (
            {"ff_visible": np.array([[False, False], [False, True]])},
            r"ff_visible\[l, j\] may be true only for a UGV goal l and a MAV goal j",
        ),
        (
            {"cf_visible": np.array([[True, False], [False, False]])},
            r"cf_visible\[k, j\] may be true only for a UGV k and a MAV goal j",
        ),
        ({"cf_visible": np.zeros((3, 2), dtype=bool)}, "cf_visible must be a bool array"),
        ({"min_separation_m": -1.0}, "min_separation_m must be a finite number >= 0"),
        ({"cost_floor_m": 0.0}, "cost_floor_m must be a finite number > 0"),
        ({"goal_distances_m": np.ones((3, 3))}, r"goal_distances_m must have shape \(2, 2\)"),
        ({"rendezvous_m": np.full((2, 2), np.nan)}, "rendezvous_m must be >= 0 or inf"),
    ],
)
def test_bad_input_gets_a_specific_error(overrides: dict[str, Any], message: str) -> None:
    """Each kind of inconsistency names the field and what is wrong."""
    with pytest.raises(AllocationError, match=message):
        _problem(**overrides)


def test_unknown_goal_kind_is_refused() -> None:
    """Goal kinds are ugv, mav_active or mav_passive."""
    with pytest.raises(AllocationError, match="goal kind must be one of"):
        Goal(frontier_id=0, cell=(0, 0), xy_m=(0.0, 0.0), kind="floor")


def test_registry_holds_the_three_allocators() -> None:
    """ip, incremental and nearest are registered and made by name."""
    assert sorted(ALLOCATORS) == ["incremental", "ip", "nearest"]
    for name in ALLOCATORS:
        assert make_allocator(name).name == name
    with pytest.raises(AllocationError, match="unknown allocator 'best'"):
        make_allocator("best")


def test_nearest_on_the_old_homogeneous_problem_is_unchanged() -> None:
    """Without goal kinds or MAVs, nearest is still the row-wise argmin (first on ties)."""
    problem = AllocationProblem(
        robot_ids=("a", "b", "c"),
        kinds=("ugv", "ugv", "ugv"),
        goals=_goals("ugv", "ugv"),
        costs_m=np.array([[3.0, 1.0], [2.0, 2.0], [np.inf, np.inf]]),
    )
    assert NearestAllocator().allocate(problem).goal_of == {"a": 1, "b": 0, "c": None}


def test_nearest_gives_mavs_mav_goals() -> None:
    """A MAV takes its closest MAV goal, a UGV its closest UGV goal, whatever else is closer."""
    problem = _problem(
        goals=_goals("ugv", "mav_passive", "mav_active"),
        costs_m=np.array([[5.0, 0.1, 0.1], [0.1, 3.0, 2.0]]),
    )
    got = NearestAllocator().allocate(problem)
    assert got.goal_of == {"u": 0, "m": 2}
    assert got.launch == {"m": "u"}
