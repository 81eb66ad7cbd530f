"""Plan inspection tours: problem in, robot tours (viewpoint ids and coordinates) out."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from coordinator.errors import WatchmanError
from coordinator.watchman.environment import XY
from coordinator.watchman.gtsp import check_solution
from coordinator.watchman.metric import reduce_to_gtsp
from coordinator.watchman.problem import DepotMode, InspectionProblem
from coordinator.watchman.solver import GtspSolver


@dataclass(frozen=True, slots=True, kw_only=True)
class WatchmanPlan:
    """Tours for ``m`` robots and the evidence about their quality.

    Attributes:
        tours: viewpoint ids (indices into ``problem.viewpoints``) visited by each robot.
        paths: each robot's full polyline from its start depot through its viewpoints (and
            any routing points on shortest paths) to its finish depot.
        finish_depots: position where each robot ends.
        total_length: sum of the path lengths.
        seen_targets: targets seen from the tours (every target, by construction).
        proven_optimal: the solver proved ``total_length`` minimal.
        gap: relative gap to the proven lower bound (0 when proven optimal).
        lower_bound: proven lower bound on the minimum total length (0 when none).
        has_bound: whether the solver proved a bound at all (else gap and bound mean nothing).
        solve_time_s: solver wall time.
        rounding_error_bound: worst-case effect of integer scaling inside the solver.
        solver: which solver returned the tours (and proved their bound).
        found_by: which solver produced the tours (an exact solver's warm start, say).
        time_to_best_s: when, in the solve, the tours were found (``None``: not reported).
    """

    tours: tuple[tuple[int, ...], ...]
    paths: tuple[tuple[XY, ...], ...]
    finish_depots: tuple[XY, ...]
    total_length: float
    seen_targets: tuple[int, ...]
    proven_optimal: bool
    gap: float
    lower_bound: float
    solve_time_s: float
    rounding_error_bound: float
    solver: str
    has_bound: bool = True
    found_by: str = ""
    time_to_best_s: float | None = None


def plan_inspection(
    problem: InspectionProblem, robots: int, mode: DepotMode, solver: GtspSolver
) -> WatchmanPlan:
    """Reduce ``problem`` to a GTSP (thesis §2.4 steps 1–2), solve it, map tours back."""
    red = reduce_to_gtsp(problem, robots, mode)
    sol = solver.solve(red.instance)
    check_solution(red.instance, sol.routes, sol.finishes)
    g = red.graph
    tours, paths, ends = [], [], []
    seen: set[int] = set()
    for r, route in enumerate(sol.routes):
        nodes = [red.start_nodes[r], *(red.viewpoint_of[v] for v in route)]
        nodes.append(red.finish_nodes[sol.finishes[r]])
        full = [nodes[0]]
        for a, b in itertools.pairwise(nodes):
            if a != b:
                full.extend(g.path(a, b)[1:])
        tours.append(tuple(red.viewpoint_of[v] for v in route))
        paths.append(tuple(g.points[k] for k in full))
        ends.append(g.points[nodes[-1]])
        for v in route:
            seen.update(red.targets_of[v])
    if len(seen) != len(problem.targets):
        raise WatchmanError("internal error: the tours miss a target")
    return WatchmanPlan(
        tours=tuple(tours),
        paths=tuple(paths),
        finish_depots=tuple(ends),
        total_length=sol.cost,
        seen_targets=tuple(sorted(seen)),
        proven_optimal=sol.proven_optimal,
        gap=sol.gap,
        lower_bound=sol.lower_bound,
        has_bound=sol.has_bound,
        solve_time_s=sol.solve_time_s,
        rounding_error_bound=sol.rounding_error_bound,
        solver=sol.solver,
        found_by=sol.producer,
        time_to_best_s=sol.time_to_best_s,
    )
