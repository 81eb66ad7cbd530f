"""Heuristic GTSP solver: PyVRP's iterated local search on client groups.

The registry's ``heuristic``. Measured against the OR-Tools routing models
(:mod:`coordinator.watchman.routing`) at equal wall time on every GTSPLIB instance in
tests/data/gtsp and on the thesis-sized watchman instances (``benchmarks/bench_gtsp.py``,
numbers in docs/watchman.md): PyVRP reaches the best known tour on every GTSPLIB instance,
40d198 included (OR-Tools ends about 1 % above it), and is never worse on the watchman
instances. The model (:mod:`coordinator.watchman.pyvrp_model`) covers every instance
the family solves: closed tours, several robots with fixed or free pairing, overlapping
clusters.

Time: ``time_limit_s`` is the wall time of the whole solve (model building, the optional LP
bound, the search). The search is deterministic for a given ``seed`` and ``max_iterations``;
with only a time limit the number of iterations, and so the tour, depends on the machine.
The result names the solver (``"pyvrp"``) and the time at which the returned tour was
found (``time_to_best_s``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from pyvrp import Solution, solve

from coordinator.errors import WatchmanError
from coordinator.watchman.gtsp import (
    GtspInstance,
    GtspSolution,
    check_solution,
    route_cost,
    shortcut,
    shortcut_routes,
    single_vertex_tour,
)
from coordinator.watchman.milp import lp_lower_bound
from coordinator.watchman.pyvrp_model import FINISH, VERTEX, PyVrpModel, build_model
from coordinator.watchman.routing import RoutingSolver

__all__ = ["HeuristicSolver", "PyVrpSolver", "heuristic_solver"]


class _Stop:
    """PyVRP stopping criterion: a deadline and an iteration cap; records time to best."""

    def __init__(
        self, deadline: float, max_iterations: int | None, t0: float, max_stall: int | None
    ) -> None:
        self.deadline, self.max_iterations, self.t0 = deadline, max_iterations, t0
        self.max_stall = max_stall
        self.iterations = 0
        self.best_iteration = 0
        self.best = math.inf
        self.time_to_best_s = 0.0

    def __call__(self, best_cost: float) -> bool:
        now = time.perf_counter()
        if best_cost < self.best:
            self.best, self.time_to_best_s = best_cost, now - self.t0
            self.best_iteration = self.iterations
        self.iterations += 1
        if self.max_iterations is not None and self.iterations > self.max_iterations:
            return True
        if self.max_stall is not None and self.iterations - self.best_iteration > self.max_stall:
            return True
        return now >= self.deadline


@dataclass(frozen=True, slots=True, kw_only=True)
class PyVrpSolver:
    """PyVRP's iterated local search on the GTSP's client groups.

    Attributes:
        time_limit_s: wall time of the whole solve.
        seed: seed of PyVRP's random number stream.
        max_iterations: stop after this many iterations (``None``: only the time limit).
        resolution: integer cost of the longest arc after scaling (real costs only).
        bound_fraction: share of the time limit spent first on an LP lower bound (the
            MILP's root cutting-plane loop) so that a gap can be reported; 0 skips it.
        max_stall: stop after this many iterations without a better solution (``None``:
            no such stop); like ``max_iterations`` it keeps the result deterministic.
    """

    time_limit_s: float = 2.0
    seed: int = 0
    max_iterations: int | None = None
    max_stall: int | None = None
    resolution: int = 1_000_000
    bound_fraction: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.time_limit_s) and self.time_limit_s > 0):
            raise WatchmanError(
                f"time_limit_s must be a finite number > 0, got {self.time_limit_s}"
            )
        if self.max_iterations is not None and self.max_iterations < 1:
            raise WatchmanError(f"max_iterations must be >= 1 or None, got {self.max_iterations}")
        if self.max_stall is not None and self.max_stall < 1:
            raise WatchmanError(f"max_stall must be >= 1 or None, got {self.max_stall}")
        if not 0 <= self.bound_fraction < 1:
            raise WatchmanError(f"bound_fraction must be in [0, 1), got {self.bound_fraction}")
        if not 100 <= self.resolution <= 10**9:
            raise WatchmanError(f"resolution must be in [100, 1e9], got {self.resolution}")

    def solve(self, instance: GtspInstance) -> GtspSolution:
        """Best routes found within the time limit (or the iteration cap)."""
        t0 = time.perf_counter()
        deadline = t0 + self.time_limit_s
        single = single_vertex_tour(instance)
        if single is not None:
            return _result(instance, single, 0.0, 0.0, t0)
        bound = 0.0
        if self.bound_fraction > 0:
            bound = lp_lower_bound(instance, self.bound_fraction * self.time_limit_s)
        model = build_model(instance, self.resolution)
        stop = _Stop(deadline, self.max_iterations, t0, self.max_stall)
        res = solve(model.data, stop, seed=self.seed, collect_stats=False, display=False)
        routes, finishes = _decode(instance, model, res.best)
        check_solution(instance, routes, finishes)
        cost = route_cost(instance, routes, finishes)
        arcs = sum(len(r) + 1 for r in routes)
        rounding = 0.0 if model.exact_costs else arcs / model.scale
        sol = GtspSolution(
            routes=routes, finishes=finishes, cost=cost, lower_bound=min(bound, cost)
        )
        return _result(instance, sol, rounding, stop.time_to_best_s, t0)


def heuristic_solver(time_limit_s: float, size_hint: int) -> HeuristicSolver:
    """The registry's ``"heuristic"``: the search runs to ``time_limit_s``, a fifth of it
    first on an LP lower bound so that the result carries a gap (as the OR-Tools
    heuristic did)."""
    return HeuristicSolver(time_limit_s=time_limit_s)


def _decode(
    inst: GtspInstance, model: PyVrpModel, sol: Solution
) -> tuple[tuple[tuple[int, ...], ...], tuple[int, ...]]:
    """Routes and finishes of a PyVRP solution; raises if it used a forbidden arc."""
    if not sol.is_feasible() or not sol.is_complete():
        raise WatchmanError("PyVRP found no feasible routes; raise the time limit")
    used = [r for r in sol.routes() if r.num_clients() > 0]
    if sol.distance() >= model.forbidden or (model.fixed_cost and len(used) != 1):
        raise WatchmanError("PyVRP's routes use an arc outside the GTSP; raise the time limit")
    kind, value = model.client_kind, model.client_value
    if inst.closed:
        (route,) = used
        visits = [value[a.idx] for a in route if a.is_client()]
        tour = shortcut([model.depot_vertex[route.start_depot()], *visits])
        return (tour,), ()
    per_robot: list[tuple[int, ...]] = [()] * inst.m
    finishes = list(range(inst.m))
    for route in used:
        r = route.vehicle_type()
        clients = [a.idx for a in route if a.is_client()]
        per_robot[r] = tuple(value[c] for c in clients if kind[c] == VERTEX)
        fins = [value[c] for c in clients if kind[c] == FINISH]
        if fins:
            finishes[r] = fins[0]
    return shortcut_routes(per_robot), tuple(finishes)


def _result(
    inst: GtspInstance, sol: GtspSolution, rounding: float, to_best: float, t0: float
) -> GtspSolution:
    return GtspSolution(
        routes=sol.routes,
        finishes=sol.finishes,
        cost=sol.cost,
        lower_bound=sol.lower_bound,
        proven_optimal=sol.proven_optimal,
        solve_time_s=time.perf_counter() - t0,
        time_to_best_s=to_best,
        rounding_error_bound=rounding,
        solver="pyvrp",
        nodes=inst.n,
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class HeuristicSolver:
    """The registry's ``heuristic``: PyVRP, with OR-Tools beside it on watchman GTSPs.

    On GTSPs with exactly one vertex per disjoint cluster (GTSPLIB) PyVRP has the whole
    time. Where clusters overlap (the watchman reduction), PyVRP's groups of vertex copies
    must move every copy of a viewpoint at once and it sometimes stalls a few tenths of a
    percent above the optimum, where OR-Tools' ``active`` model (one node per viewpoint)
    does not; there PyVRP takes ``pyvrp_share`` of the time and OR-Tools the rest, and the
    shorter routes win (measured in ``benchmarks/bench_gtsp.py``, see docs/watchman.md).

    Attributes:
        time_limit_s: wall time of the whole solve, the LP bound included.
        seed: PyVRP's seed.
        bound_fraction: share of the time spent first on an LP lower bound (0: none).
        pyvrp_share: PyVRP's share of the search time on watchman GTSPs.
        max_stall: PyVRP stops after this many iterations without improvement (``None``:
            it runs to its time); OR-Tools, where it runs, then has the time left.
    """

    time_limit_s: float = 2.0
    seed: int = 0
    bound_fraction: float = 0.2
    pyvrp_share: float = 0.25
    max_stall: int | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.time_limit_s) and self.time_limit_s > 0):
            raise WatchmanError(
                f"time_limit_s must be a finite number > 0, got {self.time_limit_s}"
            )
        if not 0 <= self.bound_fraction < 1:
            raise WatchmanError(f"bound_fraction must be in [0, 1), got {self.bound_fraction}")
        if not 0 < self.pyvrp_share <= 1:
            raise WatchmanError(f"pyvrp_share must be in (0, 1], got {self.pyvrp_share}")

    def solve(self, instance: GtspInstance) -> GtspSolution:
        """The shorter of the two searches' routes, with the LP bound if one was asked."""
        t0 = time.perf_counter()
        bound = 0.0
        if self.bound_fraction > 0 and single_vertex_tour(instance) is None:
            bound = lp_lower_bound(instance, self.bound_fraction * self.time_limit_s)
        left = max(0.01, self.time_limit_s - (time.perf_counter() - t0))
        share = 1.0 if instance.exactly_one else self.pyvrp_share
        best: GtspSolution | None = None
        to_best = 0.0
        try:
            best = PyVrpSolver(
                time_limit_s=max(0.01, share * left), seed=self.seed, max_stall=self.max_stall
            ).solve(instance)
            to_best = (best.time_to_best_s or 0.0) + (time.perf_counter() - t0 - best.solve_time_s)
        except WatchmanError:
            pass  # no feasible routes in a tiny slice of time: OR-Tools takes it all
        left = self.time_limit_s - (time.perf_counter() - t0)
        if best is None or (share < 1 and left > 0.01):
            start = time.perf_counter() - t0
            other = RoutingSolver(time_limit_s=max(0.01, left), bound_fraction=0.0).solve(instance)
            if best is None or other.cost < best.cost - 1e-9 * max(1.0, best.cost):
                best, to_best = other, start + other.solve_time_s
        return GtspSolution(
            routes=best.routes,
            finishes=best.finishes,
            cost=best.cost,
            lower_bound=min(bound, best.cost),
            solve_time_s=time.perf_counter() - t0,
            time_to_best_s=to_best,
            rounding_error_bound=best.rounding_error_bound,
            solver=best.solver,
            nodes=instance.n,
        )
