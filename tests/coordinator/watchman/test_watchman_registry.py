"""Every solver of the registry against the brute-force oracle; the registry's own contract."""

from __future__ import annotations

import pytest

from coordinator.errors import WatchmanError
from coordinator.watchman import (
    SOLVERS,
    Pairing,
    brute_force_gtsp,
    check_solution,
    make_solver,
    route_cost,
)
from tests.coordinator.watchman.conftest import Builder, random_instance

#: Time limit per solve: enough for the exact solvers to prove 5-vertex optima.
LIMIT_S = 5.0
CASES = [(0, "free", 2), (1, "own", 2), (2, "same", 3), (3, "same-finish", 2), (4, "closed", 1)]


@pytest.mark.parametrize("name", list(SOLVERS))
@pytest.mark.parametrize(("seed", "layout", "m"), CASES)
def test_registered_solver_against_brute_force(
    make_instance: Builder, name: str, seed: int, layout: str, m: int
) -> None:
    """Feasible routes, the cost they claim, never below the optimum, optimal when proven."""
    inst = make_instance(seed, n=5, k=3, m=m, layout=layout)
    solver = SOLVERS[name](LIMIT_S, inst.n)
    if name == "noon-bean" and inst.pairing is Pairing.FIXED and m > 1:
        with pytest.raises(WatchmanError, match="own depots"):
            solver.solve(inst)
        return
    sol = solver.solve(inst)
    best = brute_force_gtsp(inst).cost
    check_solution(inst, sol.routes, sol.finishes)
    assert sol.cost == pytest.approx(route_cost(inst, sol.routes, sol.finishes))
    assert sol.cost >= best - 1e-9
    assert sol.lower_bound <= best + 1e-9
    assert sol.nodes > 0
    if sol.proven_optimal:
        assert sol.cost <= best + sol.rounding_error_bound + 1e-9


def test_exact_and_brute_force_always_prove() -> None:
    """The registry's exact solvers prove the optimum of a tiny instance."""
    inst = random_instance(7, n=5, k=3, m=2, layout="free")
    for name in ("exact", "brute-force"):
        assert make_solver(name, LIMIT_S, inst.n).solve(inst).proven_optimal


def test_make_solver_names_every_registered_solver_when_unknown() -> None:
    """An unknown name is refused with the list of registered names."""
    with pytest.raises(WatchmanError) as err:
        make_solver("concorde", 1.0)
    assert all(name in str(err.value) for name in SOLVERS)
