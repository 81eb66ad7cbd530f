"""The ``ip`` allocator against the brute-force oracle, and its two backends against each other."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coordinator.allocation import (
    AllocationError,
    AllocationProblem,
    Goal,
    IncrementalAllocator,
    IpAllocator,
    violations,
)
from coordinator.brute_allocation import brute_force_allocation
from coordinator.ip_matrix import build_matrix, solve_matrix
from coordinator.ip_model import solve_cvxpy
from tests.coordinator.allocation_instances import random_problem

SEEDS = range(12)


@pytest.mark.parametrize("seed", SEEDS)
def test_ip_objective_equals_the_brute_force_optimum(seed: int) -> None:
    """On tiny random instances the IP reaches the best objective of all feasible allotments."""
    problem = random_problem(np.random.default_rng(seed))
    best = brute_force_allocation(problem)
    got = IpAllocator().allocate(problem)
    assert violations(problem, got) == []
    assert got.objective == pytest.approx(best.objective, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_ip_with_three_ugvs_equals_the_brute_force_optimum(seed: int) -> None:
    """More UGVs than MAVs, several transitions competing for the same UGV."""
    rng = np.random.default_rng(100 + seed)
    problem = random_problem(rng, n_ugv=3, n_mav=2, n_ugv_goals=3, n_mav_goals=2)
    best = brute_force_allocation(problem)
    assert IpAllocator().allocate(problem).objective == pytest.approx(best.objective, abs=1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_relaxed_ip_equals_the_relaxed_brute_force(seed: int) -> None:
    """Without Eq. 7 and C, the IP still matches the oracle enumerating the same relaxation."""
    problem = random_problem(np.random.default_rng(200 + seed))
    best = brute_force_allocation(problem, visibility=False, separation=False)
    got = IpAllocator(visibility=False, separation=False).allocate(problem)
    assert got.objective == pytest.approx(best.objective, abs=1e-9)
    assert got.objective >= IpAllocator().allocate(problem).objective - 1e-9


@pytest.mark.parametrize("seed", range(6))
def test_homogeneous_ip_is_eq_1_and_matches_brute_force(seed: int) -> None:
    """With UGVs only the program is Eq. 1: sum of V/D, one goal per robot and robot per goal."""
    problem = random_problem(np.random.default_rng(300 + seed), n_ugv=3, n_mav=0, n_ugv_goals=5)
    best = brute_force_allocation(problem)
    got = IpAllocator().allocate(problem)
    assert got.objective == pytest.approx(best.objective, abs=1e-9)
    value = sum(
        problem.utility[g] / max(problem.costs_m[i, g], problem.cost_floor_m)  # type: ignore[index]
        for i, g in enumerate(got.goal_of.values())
        if g is not None
    )
    assert got.objective == pytest.approx(value)


@pytest.mark.parametrize("seed", range(8))
def test_cvxpy_model_and_matrix_fast_path_agree(seed: int) -> None:
    """The cvxpy model (source of truth) and the sparse HiGHS build reach the same objective."""
    rng = np.random.default_rng(400 + seed)
    problem = random_problem(rng, n_ugv=3, n_mav=3, n_ugv_goals=8, n_mav_goals=6)
    fast = IpAllocator().allocate(problem)
    reference = IpAllocator(backend="cvxpy").allocate(problem)
    assert violations(problem, reference) == []
    assert fast.objective == pytest.approx(reference.objective, rel=1e-9, abs=1e-9)


def test_backends_agree_when_relaxed() -> None:
    """Both backends drop Eq. 7 and C the same way."""
    problem = random_problem(np.random.default_rng(7), n_ugv=3, n_mav=3, n_ugv_goals=8)
    fast = IpAllocator(visibility=False, separation=False).allocate(problem)
    reference = solve_cvxpy(problem, visibility=False, separation=False)
    assert fast.objective == pytest.approx(reference.objective, abs=1e-9)


@pytest.mark.parametrize("seed", range(10))
def test_ip_is_never_below_incremental(seed: int) -> None:
    """On the same inputs the optimum is at least the greedy allotment's objective."""
    rng = np.random.default_rng(500 + seed)
    problem = random_problem(rng, n_ugv=4, n_mav=3, n_ugv_goals=12, n_mav_goals=8)
    ip = IpAllocator().allocate(problem)
    greedy = IncrementalAllocator().allocate(problem)
    assert ip.objective >= greedy.objective - 1e-9


def _line(xs: list[float], kinds: list[str]) -> tuple[Goal, ...]:
    return tuple(
        Goal(frontier_id=j, cell=(j, 0), xy_m=(x, 0.0), kind=k)
        for j, (x, k) in enumerate(zip(xs, kinds, strict=True))
    )


def test_ip_keeps_a_ugv_in_place_to_watch_a_mav() -> None:
    """Eq. 7: the only watcher of the MAV's goal is a UGV staying put, so it gets no frontier."""
    goals = _line([5.0, 9.0], ["ugv", "mav_passive"])
    cf = np.zeros((2, 2), dtype=bool)
    cf[0, 1] = True
    problem = AllocationProblem(
        robot_ids=("u", "m"),
        kinds=("ugv", "mav"),
        goals=goals,
        costs_m=np.array([[5.0, np.inf], [np.inf, 1.0]]),
        utility=np.array([10.0, 10.0]),
        follows=(None, "u"),
        mav_states=(None, "passive"),
        cf_visible=cf,
    )
    got = IpAllocator().allocate(problem)
    assert got.goal_of == {"u": None, "m": 1}
    assert got.watcher_of == {"m": "u"}
    assert got.launch == {"m": "u"}
    assert got.mav_state_after(problem) == {"m": "active"}
    assert got.objective == pytest.approx(10.0)


def test_ip_recalls_an_active_mav_without_frontiers() -> None:
    """ha: an active MAV with no reachable MAV goal rejoins the UGV (Eq. 6's last term)."""
    problem = AllocationProblem(
        robot_ids=("u1", "u2", "m"),
        kinds=("ugv", "ugv", "mav"),
        goals=_line([1.0], ["ugv"]),
        costs_m=np.array([[1.0], [2.0], [np.inf]]),
        mav_states=(None, None, "active"),
        rendezvous_m=np.array([[0, 0, 4.0], [0, 0, 2.0], [4.0, 2.0, 0]]),
    )
    got = IpAllocator().allocate(problem)
    assert got.recall == {"m": "u2"}
    assert got.mav_state_after(problem) == {"m": "passive"}
    assert got.objective == pytest.approx(1.0 / 1.0 + 1.0 / 2.0)


def test_minimum_distance_keeps_allotted_goals_apart() -> None:
    """Two UGVs do not both take goals closer than C, even when that is worth more."""
    problem = AllocationProblem(
        robot_ids=("a", "b"),
        kinds=("ugv", "ugv"),
        goals=_line([0.0, 0.5, 3.0], ["ugv", "ugv", "ugv"]),
        costs_m=np.array([[1.0, 1.0, 10.0], [1.0, 1.0, 10.0]]),
        min_separation_m=1.0,
    )
    got = IpAllocator().allocate(problem)
    taken = sorted(g for g in got.goal_of.values() if g is not None)
    assert taken in ([0, 2], [1, 2])


def test_fractional_lp_relaxation_falls_back_to_branch_and_cut() -> None:
    """Three goals pairwise closer than C: the LP takes half of each (1.5), the IP one (1)."""
    problem = AllocationProblem(
        robot_ids=("a", "b", "c"),
        kinds=("ugv", "ugv", "ugv"),
        goals=tuple(
            Goal(frontier_id=j, cell=(j, 0), xy_m=xy)
            for j, xy in enumerate([(0.0, 0.0), (0.6, 0.0), (0.3, 0.5)])
        ),
        costs_m=np.ones((3, 3)),
        min_separation_m=1.0,
    )
    for lp_first in (True, False):
        got = solve_matrix(problem, lp_first=lp_first)
        assert got.objective == pytest.approx(1.0)
        assert violations(problem, got) == []
    assert brute_force_allocation(problem).objective == pytest.approx(1.0)


@pytest.mark.parametrize("seed", range(4))
def test_lp_first_and_plain_mip_agree(seed: int) -> None:
    """Stopping at an integral LP optimum gives the branch-and-cut objective."""
    problem = random_problem(np.random.default_rng(600 + seed), n_ugv=3, n_mav=3, n_ugv_goals=8)
    fast = solve_matrix(problem)
    plain = solve_matrix(problem, lp_first=False, presolve=True)
    assert fast.objective == pytest.approx(plain.objective, rel=1e-9, abs=1e-9)


def test_allocation_reports_build_and_solve_times() -> None:
    """Build and solve time are measured separately, for both backends."""
    problem = random_problem(np.random.default_rng(3))
    for backend in ("matrix", "cvxpy"):
        got = IpAllocator(backend=backend).allocate(problem)
        assert got.build_time_s > 0
        assert got.solve_time_s > 0
        assert math.isfinite(got.objective)


def test_matrix_has_one_column_per_allowed_pair() -> None:
    """Only reachable pairs of matching kinds become variables."""
    problem = random_problem(np.random.default_rng(11))
    model = build_matrix(problem)
    for r, g in zip(model.go_robot, model.go_goal, strict=True):
        assert math.isfinite(problem.costs_m[r, g])
        assert (problem.kinds[r] == "mav") == problem.goals[g].for_mav


def test_empty_problem_gives_no_goals() -> None:
    """No goals: every robot gets None, with a zero objective."""
    problem = AllocationProblem(
        robot_ids=("a",), kinds=("ugv",), goals=(), costs_m=np.zeros((1, 0))
    )
    for backend in ("matrix", "cvxpy"):
        got = IpAllocator(backend=backend).allocate(problem)
        assert got.goal_of == {"a": None}
        assert got.objective == 0.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"backend": "glpk"}, "backend must be one of"),
        ({"time_limit_s": 0.0}, "time_limit_s must be"),
        ({"mip_rel_gap": -1.0}, "mip_rel_gap must be"),
    ],
)
def test_bad_ip_options_are_refused(kwargs: dict[str, object], message: str) -> None:
    """Options are checked when the allocator is made."""
    with pytest.raises(AllocationError, match=message):
        IpAllocator(**kwargs)  # type: ignore[arg-type]
