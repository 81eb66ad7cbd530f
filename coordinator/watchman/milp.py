"""Exact GTSP solver: HiGHS branch and cut with separated subtour constraints.

Formulation (on the GTSP directly, real-valued costs, no scaling): binary arc variables
``x`` over vertices and depot nodes, binary visit variables ``y``; every visited vertex has
one arc in and one out, every start depot one arc out, every finish depot one arc in, every
cluster is covered. Two families of cuts are added up front:

* cluster entry, ``x(δ⁻(C_i)) >= 1``: some route must enter each target's viewpoint set
  from outside (valid because depots lie outside every cluster); without it the root bound
  stays far below the optimum;
* two-cycle elimination ``x_uv + x_vu <= y_u``.

Subtours are separated on integer solutions and the MILP is re-solved with the new cuts
until no subtour remains (proven optimal) or the time limit is hit (gap reported from
HiGHS's dual bound, which is a valid bound because every cut added is valid).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from coordinator.errors import WatchmanError
from coordinator.watchman.gtsp import (
    GtspInstance,
    GtspSolution,
    check_solution,
    route_cost,
    single_vertex_tour,
)
from coordinator.watchman.milp_model import MilpModel
from coordinator.watchman.solver import GtspSolver


@dataclass(frozen=True, slots=True, kw_only=True)
class MilpSolver:
    """HiGHS branch and cut on the GTSP.

    Attributes:
        time_limit_s: wall-time budget for all rounds together.
        warm_start: a solver whose solution seeds the incumbent (``None``: no seed).
        mip_rel_gap: relative gap at which HiGHS declares a round optimal.
        strengthen: add the cluster-entry cuts and the root min-cut loop (``False`` leaves
            plain integer subtour separation, the baseline of the benchmark).
    """

    time_limit_s: float = 60.0
    warm_start: GtspSolver | None = None
    mip_rel_gap: float = 1e-7
    strengthen: bool = True

    def __post_init__(self) -> None:
        if not self.time_limit_s > 0:
            raise WatchmanError(f"time_limit_s must be > 0, got {self.time_limit_s}")
        if not 0 <= self.mip_rel_gap < 1:
            raise WatchmanError(f"mip_rel_gap must be in [0, 1), got {self.mip_rel_gap}")

    def solve(self, instance: GtspInstance) -> GtspSolution:
        """Solve to proven optimality or until the time limit."""
        t0 = time.perf_counter()
        single = single_vertex_tour(instance)
        if single is not None:
            return _result(instance, single, single.cost, True, t0)
        model = MilpModel(instance, self.strengthen)
        lower = 0.0
        if self.strengthen:
            lower = model.root_cuts(t0 + self.time_limit_s / 2)
        best: GtspSolution | None = None
        if self.warm_start is not None:
            seed_t0 = time.perf_counter() - t0
            seed = self.warm_start.solve(instance)
            check_solution(instance, seed.routes, seed.finishes)
            found = seed.solve_time_s if seed.time_to_best_s is None else seed.time_to_best_s
            best = GtspSolution(
                routes=seed.routes,
                finishes=seed.finishes,
                cost=seed.cost,
                time_to_best_s=min(seed_t0 + found, time.perf_counter() - t0),
                found_by=seed.producer,
            )
        while True:
            left = self.time_limit_s - (time.perf_counter() - t0)
            if left <= 0:
                break
            result = model.run(left, self.mip_rel_gap, best)
            if result is None:
                raise WatchmanError("the GTSP MILP is infeasible: some cluster cannot be served")
            finished, bound, routes, finishes, cuts = result
            lower = max(lower, bound)
            if not cuts:
                cost = route_cost(instance, routes, finishes)
                if best is None or cost < best.cost - 1e-9:
                    best = GtspSolution(
                        routes=routes,
                        finishes=finishes,
                        cost=cost,
                        time_to_best_s=time.perf_counter() - t0,
                        found_by="milp",
                    )
                if finished:
                    lower = max(lower, min(bound, best.cost))
                    return _result(instance, best, lower, True, t0)
            if not finished:
                break
            model.add_rows(cuts)
        if best is None:
            raise WatchmanError(
                f"no feasible tour found within {self.time_limit_s} s; raise the time limit "
                "or give a warm-start solver"
            )
        proven = best.cost - lower <= self.mip_rel_gap * max(1.0, best.cost) + 1e-9
        return _result(instance, best, lower, proven, t0)


def lp_lower_bound(instance: GtspInstance, time_limit_s: float) -> float:
    """A valid lower bound on the optimum: the LP relaxation strengthened by the root cuts."""
    t0 = time.perf_counter()
    if single_vertex_tour(instance) is not None:
        return 0.0
    return MilpModel(instance, True).root_cuts(t0 + time_limit_s)


def _result(
    instance: GtspInstance, best: GtspSolution, lower: float, proven: bool, t0: float
) -> GtspSolution:
    return GtspSolution(
        routes=best.routes,
        finishes=best.finishes,
        cost=best.cost,
        lower_bound=min(lower, best.cost),
        proven_optimal=proven,
        solve_time_s=time.perf_counter() - t0,
        time_to_best_s=time.perf_counter() - t0
        if best.time_to_best_s is None
        else best.time_to_best_s,
        solver="milp",
        found_by=best.found_by or "milp",
        nodes=instance.n,
    )
