"""Solving a watchman GTSP the thesis's way: Noon–Bean to an ATSP, solve, map back.

Thesis §2.4 reduces the multi-robot GTSP to an asymmetric TSP and solves that with
Concorde. Here the ATSP (``build_atsp``) is handed to another solver of the family as a
TSP (a closed GTSP whose clusters are single nodes) and the tour is decoded back to robot
routes (``decode_tour``). With the default ATSP solver, OR-Tools, it is a heuristic that
proves nothing; with the exact MILP (the experiments' ``noon-bean+milp``) a proven ATSP
optimum is a proven watchman optimum up to the rounding of the integer costs.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from coordinator.errors import WatchmanError
from coordinator.watchman.gtsp import (
    GtspInstance,
    GtspSolution,
    check_solution,
    route_cost,
)
from coordinator.watchman.noon_bean import AtspReduction, build_atsp, decode_tour
from coordinator.watchman.routing import RoutingSolver
from coordinator.watchman.solver import GtspSolver, SolverFactory

#: ATSP cost units per unit of length: 0.1 mm per metre, so a 60-node tour is within 6 mm
#: of its real length (``AtspReduction.rounding_error_bound``).
ATSP_SCALE = 1e4


@dataclass(frozen=True, slots=True, kw_only=True)
class AtspRun:
    """One solve through the reduction: the decoded routes and the ATSP evidence."""

    routes: tuple[tuple[int, ...], ...]
    finishes: tuple[int, ...]
    reduction: AtspReduction
    atsp: GtspSolution

    def length_lower_bound(self) -> float:
        """A lower bound on the GTSP optimum implied by the ATSP solver's bound.

        Every ATSP tour costs at least k·β plus the scaled length of some GTSP solution, and
        the GTSP optimum maps to a tour within half a unit per edge of that (rounding), so
        (ATSP bound − k·β − nodes/2) / scale bounds the watchman length from below.
        """
        red = self.reduction
        nodes = red.cost.shape[0]
        penalties = red.beta * red.clusters
        return max(0.0, float(self.atsp.lower_bound - penalties - nodes / 2) / red.scale)


def solve_through_atsp(
    instance: GtspInstance, tsp_for_size: Callable[[int], GtspSolver], *, scale: float
) -> AtspRun:
    """Thesis §2.4 steps 3–5: reduce to an ATSP, solve it, decode, check.

    ``tsp_for_size`` builds the ATSP solver for the reduced problem's number of nodes.
    """
    red = build_atsp(instance, scale=scale)
    size = red.cost.shape[0]
    atsp = GtspInstance(
        distance=red.cost.astype(np.float64),
        clusters=tuple((v,) for v in range(size)),
        exactly_one=True,
    )
    sol = tsp_for_size(size).solve(atsp)
    routes, finishes = decode_tour(red, list(sol.routes[0]))
    check_solution(instance, routes, finishes)
    return AtspRun(routes=routes, finishes=finishes, reduction=red, atsp=sol)


def routing_tsp(time_limit_s: float, size_hint: int) -> RoutingSolver:
    """OR-Tools on the ATSP with all of its time on the search (the default ATSP solver).

    No time goes to an LP bound: ``β`` dominates the ATSP objective, so the bound says
    little about the watchman length (see :meth:`AtspRun.length_lower_bound`).
    """
    return RoutingSolver(time_limit_s=time_limit_s, bound_fraction=0.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class NoonBeanSolver:
    """GTSP -> Noon–Bean ATSP -> an ATSP solver -> routes (a :class:`GtspSolver`).

    Attributes:
        time_limit_s: time limit handed to the ATSP solver.
        scale: ATSP cost units per unit of length.
        atsp: builds the solver of the ATSP (a closed GTSP of singleton clusters) from the
            time limit and the ATSP's number of nodes; OR-Tools by default, any registry
            factory otherwise (``SOLVERS["exact"]`` proves the ATSP optimum).
    """

    time_limit_s: float = 10.0
    scale: float = ATSP_SCALE
    atsp: SolverFactory = routing_tsp

    def __post_init__(self) -> None:
        if not (0 < self.time_limit_s < float("inf")):
            raise WatchmanError(f"time_limit_s must be finite and > 0, got {self.time_limit_s}")
        if not self.scale > 0:
            raise WatchmanError(f"scale must be > 0, got {self.scale}")

    def solve(self, instance: GtspInstance) -> GtspSolution:
        """Reduce, solve the ATSP, decode, check.

        ``proven_optimal`` is the ATSP solver's proof: a proven ATSP optimum decodes to a
        GTSP optimum within ``rounding_error_bound`` (module docstring of ``noon_bean``).
        """
        t0 = time.perf_counter()
        run = solve_through_atsp(
            instance, lambda size: self.atsp(self.time_limit_s, size), scale=self.scale
        )
        return GtspSolution(
            routes=run.routes,
            finishes=run.finishes,
            cost=route_cost(instance, run.routes, run.finishes),
            lower_bound=run.length_lower_bound(),
            proven_optimal=run.atsp.proven_optimal,
            solve_time_s=time.perf_counter() - t0,
            rounding_error_bound=run.reduction.rounding_error_bound,
            solver=f"noon-bean+{run.atsp.solver}",
            nodes=run.reduction.cost.shape[0],
        )


def noon_bean(atsp: SolverFactory) -> SolverFactory:
    """A factory of Noon–Bean solvers whose ATSP is solved by ``atsp``'s solvers."""

    def factory(time_limit_s: float, size_hint: int) -> NoonBeanSolver:
        return NoonBeanSolver(time_limit_s=time_limit_s, atsp=atsp)

    return factory
