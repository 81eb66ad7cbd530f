"""The PyVRP GTSP heuristic against the brute-force oracle, and its feasibility."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coordinator.errors import WatchmanError
from coordinator.watchman import (
    GtspInstance,
    HeuristicSolver,
    PyVrpSolver,
    brute_force_gtsp,
    check_solution,
    read_gtsplib,
    route_cost,
)
from tests.coordinator.watchman.conftest import partition_instance

Builder = Callable[..., GtspInstance]
GTSP = Path(__file__).resolve().parents[2] / "data" / "gtsp"
LAYOUTS = ["free", "own", "same", "same-finish", "closed"]


CASES = [(layout, m) for layout in LAYOUTS[:-1] for m in (1, 2, 3)] + [("closed", 1)]


@pytest.mark.parametrize(("layout", "m"), CASES)
def test_pyvrp_equals_brute_force(make_instance: Builder, layout: str, m: int) -> None:
    """On small instances PyVRP's routes are as short as exhaustive enumeration's."""
    for seed in range(3):
        inst = make_instance(seed, m=m, layout=layout)
        sol = PyVrpSolver(time_limit_s=5.0, max_iterations=300, seed=seed).solve(inst)
        check_solution(inst, sol.routes, sol.finishes)
        assert sol.cost == pytest.approx(brute_force_gtsp(inst).cost, abs=1e-5)
        assert sol.cost == pytest.approx(route_cost(inst, sol.routes, sol.finishes))
        assert sol.solver == "pyvrp"


def test_pyvrp_partition_equals_brute_force() -> None:
    """Exactly one vertex per disjoint cluster (the GTSPLIB form): the brute-force optimum."""
    for seed in range(4):
        inst = partition_instance(seed, 7, 4)
        sol = PyVrpSolver(time_limit_s=5.0, max_iterations=300).solve(inst)
        assert sol.cost == pytest.approx(brute_force_gtsp(inst).cost, abs=1e-6)


@settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    seed=st.integers(0, 10_000),
    m=st.integers(1, 3),
    k=st.integers(2, 6),
    layout=st.sampled_from(LAYOUTS),
)
def test_pyvrp_tours_are_feasible(
    make_instance: Builder, seed: int, m: int, k: int, layout: str
) -> None:
    """Every cluster (overlapping ones included) is visited, no vertex twice, right depots."""
    inst = make_instance(seed, n=7, k=k, m=1 if layout == "closed" else m, layout=layout)
    sol = PyVrpSolver(time_limit_s=2.0, max_iterations=50, seed=seed).solve(inst)
    check_solution(inst, sol.routes, sol.finishes)
    seen = {v for r in sol.routes for v in r}
    assert all(seen.intersection(c) for c in inst.clusters)


@settings(
    max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(seed=st.integers(0, 10_000), n=st.integers(4, 12), k=st.integers(2, 6))
def test_pyvrp_visits_one_vertex_per_disjoint_cluster(seed: int, n: int, k: int) -> None:
    """With ``exactly_one`` the tour holds exactly one vertex of every cluster."""
    inst = partition_instance(seed, n, min(k, n))
    sol = PyVrpSolver(time_limit_s=2.0, max_iterations=50, seed=seed).solve(inst)
    (tour,) = sol.routes
    assert sorted(sum(v in c for v in tour) for c in inst.clusters) == [1] * len(inst.clusters)


def test_pyvrp_is_deterministic_by_seed() -> None:
    """Same seed and iteration cap, same tour; the time limit is not what decides it."""
    inst = read_gtsplib(GTSP / "20kroA100.gtsp").instance
    runs = [PyVrpSolver(time_limit_s=30.0, max_iterations=200, seed=3).solve(inst) for _ in "ab"]
    assert runs[0].routes == runs[1].routes


def test_pyvrp_reaches_the_optimum_of_a_gtsplib_instance() -> None:
    """20kroA100 (20 clusters): the optimal tour of Fischetti et al. (9711)."""
    inst = read_gtsplib(GTSP / "20kroA100.gtsp").instance
    sol = PyVrpSolver(time_limit_s=10.0, max_iterations=2000).solve(inst)
    assert sol.cost == 9711
    assert sol.time_to_best_s is not None and 0 <= sol.time_to_best_s <= sol.solve_time_s


def test_pyvrp_respects_the_time_limit() -> None:
    """The whole solve ends near its time limit (the search stops at the deadline)."""
    inst = read_gtsplib(GTSP / "40d198.gtsp").instance
    sol = PyVrpSolver(time_limit_s=0.5).solve(inst)
    assert sol.solve_time_s < 2.0
    check_solution(inst, sol.routes, sol.finishes)


def test_asymmetric_costs_are_solved() -> None:
    """The asymmetric 7ftv33 gets its best known tour (476)."""
    inst = read_gtsplib(GTSP / "7ftv33.gtsp").instance
    assert PyVrpSolver(time_limit_s=5.0, max_iterations=500).solve(inst).cost == 476


@pytest.mark.parametrize("layout", ["free", "own", "same"])
def test_heuristic_equals_brute_force_with_overlaps(make_instance: Builder, layout: str) -> None:
    """The registry's heuristic (PyVRP, then OR-Tools where clusters overlap) finds the
    brute-force optimum of small multi-robot instances with overlapping clusters."""
    for seed in range(2):
        inst = make_instance(seed, n=6, k=4, m=2, layout=layout)
        sol = HeuristicSolver(time_limit_s=0.4, bound_fraction=0.0).solve(inst)
        check_solution(inst, sol.routes, sol.finishes)
        assert sol.cost == pytest.approx(brute_force_gtsp(inst).cost, abs=1e-5)
        assert sol.time_to_best_s is not None and sol.time_to_best_s <= sol.solve_time_s


def test_heuristic_reports_a_bound_below_its_tour(make_instance: Builder) -> None:
    """With ``bound_fraction`` > 0 the heuristic carries an LP bound, never above its cost."""
    inst = make_instance(2, n=6, k=4, m=2, layout="free")
    sol = HeuristicSolver(time_limit_s=1.0).solve(inst)
    assert 0 < sol.lower_bound <= sol.cost + 1e-9
    assert sol.lower_bound <= brute_force_gtsp(inst).cost + 1e-6


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"time_limit_s": 0.0}, "time_limit_s"),
        ({"time_limit_s": float("inf")}, "time_limit_s"),
        ({"max_iterations": 0}, "max_iterations"),
        ({"bound_fraction": 1.0}, "bound_fraction"),
        ({"resolution": 10}, "resolution"),
    ],
)
def test_bad_pyvrp_parameters_are_rejected(kwargs: dict[str, float], match: str) -> None:
    """Bad parameters raise a WatchmanError naming the parameter."""
    with pytest.raises(WatchmanError, match=match):
        PyVrpSolver(**kwargs)  # type: ignore[arg-type]


def test_bad_heuristic_share_is_rejected() -> None:
    """A PyVRP share outside (0, 1] is refused with its name."""
    with pytest.raises(WatchmanError, match="pyvrp_share"):
        HeuristicSolver(pyvrp_share=0.0)
