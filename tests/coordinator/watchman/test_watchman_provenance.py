"""Exact solvers report which solver found the tour and count their warm start's time."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pytest

from coordinator.errors import WatchmanError
from coordinator.watchman import GtspInstance, GtspSolution, MilpSolver, brute_force_gtsp
from coordinator.watchman.gtsp_sym import SymmetricGtspSolver
from coordinator.watchman.pyvrp_solver import PyVrpSolver
from coordinator.watchman.sym_model import SymModel
from tests.coordinator.watchman.conftest import partition_instance


@dataclass(frozen=True, slots=True)
class _Fixed:
    """A warm start that returns a given solution after a fixed solve time."""

    sol: GtspSolution

    def solve(self, instance: GtspInstance) -> GtspSolution:
        return self.sol


def _seed(inst: GtspInstance, name: str) -> GtspSolution:
    opt = brute_force_gtsp(inst)
    return GtspSolution(
        routes=opt.routes, finishes=opt.finishes, cost=opt.cost, solver=name, solve_time_s=0.0
    )


def test_symmetric_solver_credits_an_optimal_seed() -> None:
    """When the seed's tour is optimal, ``found_by`` names the seed's solver."""
    inst = partition_instance(2, n=7, k=4)
    sol = SymmetricGtspSolver(time_limit_s=10, warm_start=_Fixed(_seed(inst, "seeder"))).solve(inst)
    assert sol.proven_optimal
    assert (sol.solver, sol.found_by, sol.producer) == ("milp-sym", "seeder", "seeder")
    assert sol.time_to_best_s is not None and 0 <= sol.time_to_best_s <= sol.solve_time_s


def test_milp_solver_credits_an_optimal_seed() -> None:
    """The general MILP also names an optimal seed as the tour's finder."""
    inst = partition_instance(3, n=7, k=3)
    sol = MilpSolver(time_limit_s=10, warm_start=_Fixed(_seed(inst, "seeder"))).solve(inst)
    assert sol.proven_optimal
    assert sol.producer == "seeder"
    assert sol.time_to_best_s is not None and 0 <= sol.time_to_best_s <= sol.solve_time_s


def test_solver_without_seed_credits_itself() -> None:
    """Without a warm start the symmetric solver is the tour's finder."""
    inst = partition_instance(5, n=7, k=4)
    sol = SymmetricGtspSolver(time_limit_s=10).solve(inst)
    assert sol.producer == "milp-sym"


def test_root_stops_at_the_target() -> None:
    """A root loop whose target is already met adds no cut row after the first LP."""
    inst = partition_instance(11, n=60, k=15)
    model = SymModel(inst, None)
    rows = len(model.sides)
    model.root(deadline=float("inf"), target=0.0)
    assert len(model.sides) == rows
    assert model.best_duals is not None


def _two_islands() -> GtspInstance:
    """Two far-apart groups of three clusters: the first LP's nearest-neighbour edges
    never cross between them, so the cluster cut of a group empties the restricted LP."""
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 10, (24, 2))
    pts[12:, 0] += 1000.0
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    clusters = tuple(tuple(range(4 * c, 4 * c + 4)) for c in range(6))
    return GtspInstance(distance=d, clusters=clusters, exactly_one=True)


def test_root_without_seed_recovers_from_a_restricted_infeasible_lp() -> None:
    """Without a seed tour the root still ends on an optimal LP (every edge joins)."""
    model = SymModel(_two_islands(), None)
    model.root(deadline=float("inf"))
    assert model.lp_ok
    assert model.in_model.all()


def test_two_islands_solved_without_seed() -> None:
    """The cold symmetric solver proves the general MILP's optimum on the islands."""
    inst = _two_islands()
    sol = SymmetricGtspSolver(time_limit_s=20).solve(inst)
    ref = MilpSolver(time_limit_s=20).solve(inst)
    assert sol.proven_optimal and ref.proven_optimal
    assert sol.cost == pytest.approx(ref.cost, abs=1e-6)


def test_pyvrp_stall_stop_is_deterministic() -> None:
    """With a stall stop and a seed, PyVRP returns the same tour twice."""
    inst = partition_instance(4, n=40, k=10)
    a = PyVrpSolver(time_limit_s=30, seed=3, max_stall=200).solve(inst)
    b = PyVrpSolver(time_limit_s=30, seed=3, max_stall=200).solve(inst)
    assert a.routes == b.routes


def test_pyvrp_rejects_a_zero_stall() -> None:
    """``max_stall`` must be a positive number of iterations."""
    with pytest.raises(WatchmanError, match="max_stall"):
        PyVrpSolver(max_stall=0)


@dataclass(frozen=True, slots=True)
class _Slow:
    """A warm start that takes at least ``seconds`` of wall time."""

    sol: GtspSolution
    seconds: float

    def solve(self, instance: GtspInstance) -> GtspSolution:
        time.sleep(self.seconds)
        return self.sol


def test_seed_time_counts_in_the_solve_time() -> None:
    """The symmetric solver's solve time includes the time its warm start took."""
    inst = partition_instance(6, n=7, k=4)
    sol = SymmetricGtspSolver(time_limit_s=10, warm_start=_Slow(_seed(inst, "seeder"), 0.2)).solve(
        inst
    )
    assert sol.solve_time_s >= 0.2
