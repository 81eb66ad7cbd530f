"""The incremental (greedy) allocator: best pair first, under the same constraints as the IP."""

from __future__ import annotations

import numpy as np
import pytest

from coordinator.allocation import (
    AllocationProblem,
    Goal,
    IncrementalAllocator,
    IpAllocator,
    violations,
)


def _goals(*kinds: str) -> tuple[Goal, ...]:
    return tuple(
        Goal(frontier_id=j, cell=(j, 0), xy_m=(10.0 * j, 0.0), kind=k) for j, k in enumerate(kinds)
    )


def test_greedy_takes_the_best_pair_first_and_can_miss_the_optimum() -> None:
    """a takes its V/D 10 goal, leaving b the V/D 1 goal: 11, where the IP finds 9 + 8 = 17."""
    problem = AllocationProblem(
        robot_ids=("a", "b"),
        kinds=("ugv", "ugv"),
        goals=_goals("ugv", "ugv"),
        costs_m=np.array([[1.0, 10.0 / 9.0], [10.0 / 8.0, 10.0]]),
        utility=np.array([10.0, 10.0]),
    )
    greedy = IncrementalAllocator().allocate(problem)
    assert greedy.goal_of == {"a": 0, "b": 1}
    assert greedy.objective == pytest.approx(11.0)
    assert IpAllocator().allocate(problem).objective == pytest.approx(17.0)


def test_a_mav_goal_waits_until_a_ugv_goal_that_sees_it_is_taken() -> None:
    """The MAV pair is best but infeasible until the UGV is sent to the goal that sees it."""
    ff = np.zeros((2, 2), dtype=bool)
    ff[0, 1] = True
    problem = AllocationProblem(
        robot_ids=("u", "m"),
        kinds=("ugv", "mav"),
        goals=_goals("ugv", "mav_active"),
        costs_m=np.array([[10.0, np.inf], [np.inf, 1.0]]),
        utility=np.array([1.0, 100.0]),
        mav_states=(None, "passive"),
        follows=(None, "u"),
        ff_visible=ff,
    )
    got = IncrementalAllocator().allocate(problem)
    assert got.goal_of == {"u": 0, "m": 1}
    assert got.watcher_of == {"m": "u"}
    assert violations(problem, got) == []


def test_a_ugv_is_kept_in_place_to_watch_and_gets_no_goal() -> None:
    """The only watcher is u2 where it stands: u2 stays, u1 still explores."""
    cf = np.zeros((3, 3), dtype=bool)
    cf[1, 2] = True
    problem = AllocationProblem(
        robot_ids=("u1", "u2", "m"),
        kinds=("ugv", "ugv", "mav"),
        goals=_goals("ugv", "ugv", "mav_passive"),
        costs_m=np.array([[2.0, 3.0, np.inf], [3.0, 2.0, np.inf], [np.inf, np.inf, 1.0]]),
        utility=np.array([10.0, 10.0, 100.0]),
        mav_states=(None, None, "passive"),
        follows=(None, None, "u1"),
        cf_visible=cf,
    )
    got = IncrementalAllocator().allocate(problem)
    assert got.goal_of == {"u1": 0, "u2": None, "m": 2}
    assert got.watcher_of == {"m": "u2"}
    assert got.launch == {"m": "u1"}


def test_a_mav_that_no_ugv_can_see_gets_no_goal() -> None:
    """Eq. 7 holds for the greedy too: no FF or CF pair, no MAV goal."""
    problem = AllocationProblem(
        robot_ids=("u", "m"),
        kinds=("ugv", "mav"),
        goals=_goals("ugv", "mav_passive"),
        costs_m=np.array([[1.0, np.inf], [np.inf, 1.0]]),
        mav_states=(None, "passive"),
        follows=(None, "u"),
    )
    assert IncrementalAllocator().allocate(problem).goal_of == {"u": 0, "m": None}
    relaxed = IncrementalAllocator(visibility=False).allocate(problem)
    assert relaxed.goal_of == {"u": 0, "m": 1}


def test_goals_closer_than_c_are_not_both_taken() -> None:
    """After the best pair, goals within C of it drop out (Burgard's utility update)."""
    goals = tuple(
        Goal(frontier_id=j, cell=(j, 0), xy_m=(x, 0.0)) for j, x in enumerate([0.0, 0.4, 5.0])
    )
    problem = AllocationProblem(
        robot_ids=("a", "b"),
        kinds=("ugv", "ugv"),
        goals=goals,
        costs_m=np.array([[1.0, 1.1, 9.0], [1.2, 1.0, 9.0]]),
        min_separation_m=1.0,
    )
    assert IncrementalAllocator().allocate(problem).goal_of == {"a": 0, "b": 2}
    assert IncrementalAllocator(separation=False).allocate(problem).goal_of == {"a": 0, "b": 1}


def test_an_idle_active_mav_rejoins_the_nearest_free_ugv() -> None:
    """ha: with no MAV goal, the active MAV's best pair is rejoining the closest UGV."""
    problem = AllocationProblem(
        robot_ids=("u1", "u2", "m"),
        kinds=("ugv", "ugv", "mav"),
        goals=_goals("ugv"),
        costs_m=np.array([[1.0], [1.0], [np.inf]]),
        mav_states=(None, None, "active"),
        rendezvous_m=np.array([[0, 0, 5.0], [0, 0, 2.0], [5.0, 2.0, 0]]),
    )
    got = IncrementalAllocator().allocate(problem)
    assert got.recall == {"m": "u2"}
    assert got.build_time_s > 0
    assert got.solve_time_s > 0
