"""The thesis's solving route as a solver: Noon–Bean ATSP, an ATSP solver, decoded routes."""

from __future__ import annotations

import pytest

from coordinator.errors import WatchmanError
from coordinator.watchman import (
    SOLVERS,
    NoonBeanSolver,
    brute_force_gtsp,
    check_solution,
    route_cost,
)
from tests.coordinator.watchman.conftest import Builder


@pytest.mark.parametrize(
    ("seed", "layout", "m"),
    [(1, "free", 2), (2, "same", 2), (3, "same-finish", 2), (4, "closed", 1), (5, "free", 1)],
)
def test_feasible_and_never_below_the_optimum(
    make_instance: Builder, seed: int, layout: str, m: int
) -> None:
    """Routes cover every cluster, cost what they say, and are not below brute force."""
    inst = make_instance(seed, n=5, k=3, m=m, layout=layout)
    sol = NoonBeanSolver(time_limit_s=0.5).solve(inst)
    check_solution(inst, sol.routes, sol.finishes)
    assert sol.cost == pytest.approx(route_cost(inst, sol.routes, sol.finishes))
    assert sol.cost >= brute_force_gtsp(inst).cost - 1e-9
    assert not sol.proven_optimal and sol.rounding_error_bound > 0


@pytest.mark.parametrize(
    ("seed", "layout", "m"), [(1, "free", 2), (2, "same", 2), (4, "closed", 1)]
)
def test_exact_atsp_solver_proves_the_optimum(
    make_instance: Builder, seed: int, layout: str, m: int
) -> None:
    """With the registry's exact solver on the ATSP the decoded routes are optimal."""
    inst = make_instance(seed, n=5, k=3, m=m, layout=layout)
    sol = NoonBeanSolver(time_limit_s=10.0, atsp=SOLVERS["exact"]).solve(inst)
    best = brute_force_gtsp(inst).cost
    assert sol.proven_optimal
    assert best - 1e-9 <= sol.cost <= best + sol.rounding_error_bound + 1e-9
    assert sol.lower_bound <= best + 1e-9
    assert sol.nodes == sum(len(c) for c in inst.clusters) + (
        0 if m == 1 and layout == "closed" else 2 * m
    )


def test_own_depots_are_refused(make_instance: Builder) -> None:
    """Robots bound to their own depots are outside the reduction: a clear error."""
    with pytest.raises(WatchmanError, match="own depots"):
        NoonBeanSolver(time_limit_s=0.5).solve(make_instance(1, m=2, layout="own"))
