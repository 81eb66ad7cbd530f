"""Sequential greedy for WINNERTAKESALL (Eq. 3.2; Tokekar et al. 2014), a 1/2-approximation."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from coordinator.tracking.model import TrackingProblem
from coordinator.tracking.solver import SolverOptions, TrackingSolution, solution_of

__all__ = ["GreedySolver", "greedy", "greedy_solver"]


def greedy(problem: TrackingProblem) -> dict[int, int]:
    """Robots in id order take the primitive of largest marginal gain.

    The objective is monotone submodular over a partition matroid (one primitive per robot),
    so the result is at least 1/2 of the optimum. Ties go to the smallest primitive id.
    """
    best: dict[int, float] = {}
    chosen: dict[int, int] = {}
    for r in problem.robots:

        def gain(p_sensing: tuple[tuple[int, float], ...]) -> float:
            return math.fsum(max(0.0, c - best.get(t, 0.0)) for t, c in p_sensing)

        pick = min(r.primitives, key=lambda p: (-gain(p.sensing), p.primitive_id))
        chosen[r.robot_id] = pick.primitive_id
        for t, c in pick.sensing:
            best[t] = max(best.get(t, 0.0), c)
    return chosen


@dataclass(frozen=True, slots=True, kw_only=True)
class GreedySolver:
    """``greedy`` as a member of the solver family (registry name ``"greedy"``)."""

    def solve(self, problem: TrackingProblem) -> TrackingSolution:
        """Greedy in robot id order."""
        t0 = time.perf_counter()
        return solution_of(problem, greedy(problem), t0)


def greedy_solver(options: SolverOptions) -> GreedySolver:
    """The registry's factory (greedy has no options)."""
    del options
    return GreedySolver()
