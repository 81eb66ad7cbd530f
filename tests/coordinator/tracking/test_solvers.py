"""Every registered solver, and optimal, greedy, random and lp against independent oracles."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from scipy.optimize import linprog

from coordinator.tracking.bottleneck import solve_bottleneck
from coordinator.tracking.exhaustive import exhaustive
from coordinator.tracking.greedy import greedy
from coordinator.tracking.milp import solve_cvxpy, solve_highs
from coordinator.tracking.model import (
    Primitive,
    Robot,
    TrackingProblem,
    covered_targets,
    wta_objective,
)
from coordinator.tracking.random_choice import random_choice
from coordinator.tracking.readers import load_problem
from coordinator.tracking.registry import SOLVERS
from coordinator.tracking.solver import SolverOptions
from tests.coordinator.tracking.helpers import instance_path, sata_dir, small

SEEDS = range(12)


@pytest.mark.parametrize("seed", SEEDS)
def test_milp_matches_brute_force(seed: int) -> None:
    """The HiGHS MILP reaches the exhaustive optimum of Eq. 3.2 (weighted, 2-3 primitives)."""
    p = small(seed, weighted=True, ppr=2 + seed % 2)
    res = solve_highs(p)
    _, best = exhaustive(p)
    assert res.objective == pytest.approx(best)
    assert wta_objective(p, res.chosen) == pytest.approx(best)


@pytest.mark.parametrize("seed", range(8))
def test_fast_path_matches_cvxpy_model(seed: int) -> None:
    """The tighter direct HiGHS build has the optimum of the cvxpy source-of-truth model."""
    p = small(100 + seed, weighted=True, ppr=2 + seed % 2)
    assert solve_highs(p).objective == pytest.approx(solve_cvxpy(p).objective)


def test_optimal_matches_authors_on_a_spread() -> None:
    """optimal covers optimal_covered targets on every 15th benchmark instance."""
    with open(sata_dir() / "t50_results.csv") as fh:
        rows = list(csv.DictReader(fh))
    for row in rows[::15]:
        p = load_problem(
            instance_path(row["targets"], row["degree"], row["robots"], row["instance_index"])
        )
        sol = SOLVERS["optimal"](SolverOptions()).solve(p)
        assert sol.covered == int(row["optimal_covered"]), row
        assert sol.proven_optimal


@pytest.mark.parametrize("seed", SEEDS)
def test_greedy_is_half_approximate(seed: int) -> None:
    """Greedy reaches at least half the brute-force optimum."""
    p = small(200 + seed, weighted=True)
    _, best = exhaustive(p)
    assert wta_objective(p, greedy(p)) >= best / 2 - 1e-9


def test_greedy_takes_largest_marginal_gain_in_id_order() -> None:
    """On the paper example, robot 1 takes p2 (weight 5), robot 2 p3, robot 3 p5 (gain 4 > 3)."""
    p = load_problem(sata_dir() / "test_paper_example.yaml")
    assert greedy(p) == {1: 2, 2: 3, 3: 5}


def test_random_is_reproducible_and_valid() -> None:
    """The same seed gives the same valid choice."""
    p = small(7)
    a = random_choice(p, np.random.default_rng(5))
    p.validate_choice(a)
    assert a == random_choice(p, np.random.default_rng(5))


@pytest.mark.parametrize("seed", range(6))
def test_bottleneck_matches_scipy(seed: int) -> None:
    """The max-min LP optimum equals scipy's linprog on the same LP."""
    p = small(300 + seed, weighted=True)
    pids = sorted(p.primitive_owner())
    col = {q: k for k, q in enumerate(pids)}
    n = len(pids) + 1
    a_ub, b_ub = [], []
    for r in p.robots:
        row = np.zeros(n)
        for q in r.primitives:
            row[col[q.primitive_id]] = q.robot_weight
        a_ub.append(row)
        b_ub.append(1.0)
    cover: dict[int, np.ndarray] = {}
    for r in p.robots:
        for q in r.primitives:
            for t, c in q.sensing:
                cover.setdefault(t, np.zeros(n))[col[q.primitive_id]] = -c
    for row in cover.values():
        row[-1] = 1.0
        a_ub.append(row)
        b_ub.append(0.0)
    cost = np.zeros(n)
    cost[-1] = -1.0
    ref = linprog(cost, A_ub=np.array(a_ub), b_ub=b_ub, bounds=(0, None), method="highs")
    assert solve_bottleneck(p).omega == pytest.approx(-ref.fun, rel=1e-7)


@pytest.mark.parametrize("name", list(SOLVERS))
def test_every_solver_picks_one_own_primitive_per_robot(name: str) -> None:
    """Every registered solver returns a valid choice and consistent counts."""
    p = small(11, weighted=True)
    sol = SOLVERS[name](SolverOptions()).solve(p)
    p.validate_choice(sol.chosen)
    assert sol.covered == covered_targets(p, sol.chosen)
    assert sol.objective == pytest.approx(wta_objective(p, sol.chosen))


@pytest.mark.parametrize("name", list(SOLVERS))
def test_every_solver_is_at_most_the_brute_force_optimum(name: str) -> None:
    """No registered solver beats the exhaustive optimum, and only optimal claims it."""
    for seed in range(4):
        p = small(400 + seed, weighted=True)
        sol = SOLVERS[name](SolverOptions(seed=seed)).solve(p)
        _, best = exhaustive(p)
        assert sol.objective <= best + 1e-9
        assert sol.proven_optimal == (name == "optimal")


def test_registry_lists_the_thesis_algorithms_in_cli_order() -> None:
    """The registry holds the five solvers in the order the CLI shows them."""
    assert list(SOLVERS) == ["optimal", "local", "greedy", "random", "lp"]


def test_every_solver_handles_a_problem_where_nothing_is_seen() -> None:
    """With no sensing edge at all every algorithm still picks a primitive and covers 0."""
    blind = TrackingProblem(
        robots=(
            Robot(robot_id=0, primitives=(Primitive(primitive_id=0), Primitive(primitive_id=1))),
            Robot(robot_id=1, primitives=(Primitive(primitive_id=2),)),
        ),
        targets=(0, 1),
    )
    assert solve_bottleneck(blind).omega == 0.0
    for factory in SOLVERS.values():
        sol = factory(SolverOptions()).solve(blind)
        blind.validate_choice(sol.chosen)
        assert sol.covered == 0
