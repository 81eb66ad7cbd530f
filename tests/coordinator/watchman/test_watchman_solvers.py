"""Exact and heuristic GTSP solvers against the brute-force oracle."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coordinator.errors import WatchmanError
from coordinator.watchman import (
    DepotCosts,
    GtspInstance,
    GtspSolution,
    MilpSolver,
    RoutingSolver,
    brute_force_gtsp,
    check_solution,
    route_cost,
)

Builder = Callable[..., GtspInstance]

LAYOUTS = ["free", "own", "same", "same-finish"]


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("m", [1, 2, 3])
def test_milp_equals_brute_force(make_instance: Builder, layout: str, m: int) -> None:
    """The MILP optimum equals exhaustive enumeration in every depot layout, m = 1..3."""
    for seed in range(4):
        inst = make_instance(seed, m=m, layout=layout)
        best = brute_force_gtsp(inst)
        sol = MilpSolver(time_limit_s=20).solve(inst)
        check_solution(inst, sol.routes, sol.finishes)
        assert sol.proven_optimal
        assert sol.cost == pytest.approx(best.cost, abs=1e-6)
        assert route_cost(inst, sol.routes, sol.finishes) == pytest.approx(sol.cost)


def test_milp_closed_tour_equals_brute_force(make_instance: Builder) -> None:
    """Without depots (one closed tour) the MILP optimum equals enumeration."""
    for seed in range(6):
        inst = make_instance(seed, n=6, k=4, layout="closed")
        assert MilpSolver(time_limit_s=20).solve(inst).cost == pytest.approx(
            brute_force_gtsp(inst).cost, abs=1e-6
        )


@pytest.mark.parametrize("layout", ["free", "own", "same", "closed"])
def test_routing_never_below_optimum(make_instance: Builder, layout: str) -> None:
    """The heuristic returns feasible routes whose length is never below the optimum."""
    for seed in range(3):
        inst = make_instance(seed, m=1 if layout == "closed" else 2, layout=layout)
        sol = RoutingSolver(time_limit_s=0.2).solve(inst)
        check_solution(inst, sol.routes, sol.finishes)
        assert sol.cost >= brute_force_gtsp(inst).cost - 1e-9
        assert sol.cost == pytest.approx(route_cost(inst, sol.routes, sol.finishes))


@settings(
    max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(seed=st.integers(0, 10_000), m=st.integers(1, 3))
def test_routing_covers_every_cluster(make_instance: Builder, seed: int, m: int) -> None:
    """Whatever the instance, the heuristic's routes visit every cluster."""
    inst = make_instance(seed, n=7, k=5, m=m, layout="free")
    sol = RoutingSolver(time_limit_s=0.05).solve(inst)
    seen = {v for r in sol.routes for v in r}
    assert all(seen.intersection(c) for c in inst.clusters)


def test_warm_started_milp_matches_cold(make_instance: Builder) -> None:
    """Seeding the MILP with the heuristic does not change the optimum."""
    inst = make_instance(7, n=6, k=4, m=2, layout="free")
    cold = MilpSolver(time_limit_s=20).solve(inst)
    warm = MilpSolver(time_limit_s=20, warm_start=RoutingSolver(time_limit_s=0.1)).solve(inst)
    assert warm.cost == pytest.approx(cold.cost, abs=1e-6)


def test_gap_is_relative_distance_to_bound() -> None:
    """gap = (cost - lower_bound) / cost for unproven solutions, 0 when proven."""
    sol = GtspSolution(routes=((0,),), finishes=(0,), cost=10.0, lower_bound=8.0)
    assert sol.gap == pytest.approx(0.2)
    proven = GtspSolution(routes=((0,),), finishes=(0,), cost=10.0, proven_optimal=True)
    assert proven.gap == 0.0


def test_check_solution_rejects_uncovered_cluster(make_instance: Builder) -> None:
    """A route set missing a cluster is reported as infeasible."""
    inst = make_instance(0, m=1)
    with pytest.raises(WatchmanError, match="cluster"):
        check_solution(inst, [()], [0])


def test_instance_rejects_empty_cluster() -> None:
    """A cluster with no vertex (an unseen target) is rejected with a clear message."""
    with pytest.raises(WatchmanError, match="empty"):
        GtspInstance(distance=np.zeros((2, 2)), clusters=((0,), ()))


def test_instance_rejects_nan_distance() -> None:
    """NaN distances are rejected."""
    d = np.array([[0.0, np.nan], [1.0, 0.0]])
    with pytest.raises(WatchmanError, match="finite"):
        GtspInstance(distance=d, clusters=((0,),))


def test_routing_rejects_an_infinite_time_limit() -> None:
    """The heuristic runs until its limit, so an infinite limit is refused clearly."""
    with pytest.raises(WatchmanError, match="finite"):
        RoutingSolver(time_limit_s=math.inf)


def test_depot_costs_reject_mismatched_shapes() -> None:
    """Start, finish and direct costs must agree on m robots and n vertices."""
    with pytest.raises(WatchmanError, match="finish must have shape"):
        DepotCosts(start=np.zeros((2, 3)), finish=np.zeros((3, 1)), direct=np.zeros((2, 2)))
    with pytest.raises(WatchmanError, match="direct must have shape"):
        DepotCosts(start=np.zeros((2, 3)), finish=np.zeros((3, 2)), direct=np.zeros((1, 1)))
    with pytest.raises(WatchmanError, match="m >= 1"):
        DepotCosts(start=np.zeros((0, 3)), finish=np.zeros((3, 0)), direct=np.zeros((0, 0)))


def test_instance_rejects_depot_costs_for_other_vertices() -> None:
    """Depot costs over a different number of vertices than the distance matrix are refused."""
    depots = DepotCosts(start=np.zeros((1, 3)), finish=np.zeros((3, 1)), direct=np.zeros((1, 1)))
    with pytest.raises(WatchmanError, match="reach 3 vertices"):
        GtspInstance(distance=np.zeros((2, 2)), clusters=((0,),), depots=depots)
