"""Centralized driver of the local algorithm: every robot decides on its own cut view."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from coordinator.tracking.errors import TrackingError
from coordinator.tracking.layered import local_decision
from coordinator.tracking.model import TrackingProblem
from coordinator.tracking.solver import SolverOptions, TrackingSolution, solution_of
from coordinator.tracking.views import cut_view, rounds_needed

__all__ = ["LocalRun", "LocalSolver", "bottleneck_value", "local_solver", "run_local"]


@dataclass(frozen=True, slots=True, kw_only=True)
class LocalRun:
    """Fractional x of every primitive, the rounded choice and the rounds used."""

    x: dict[int, float]
    chosen: dict[int, int]
    rounds: int


def bottleneck_value(problem: TrackingProblem, x: dict[int, float]) -> float:
    """min over targets seen by some primitive of sum c x (BOTTLENECK objective)."""
    cover: dict[int, list[float]] = {}
    for r in problem.robots:
        for p in r.primitives:
            for t, c in p.sensing:
                cover.setdefault(t, []).append(c * x[p.primitive_id])
    return min((math.fsum(v) for v in cover.values()), default=0.0)


def run_local(problem: TrackingProblem, h: int, epsilon: float) -> LocalRun:
    """Call ``local_decision`` for every robot on its view of radius ``rounds_needed(h)``."""
    radius = rounds_needed(h)
    x: dict[int, float] = {}
    chosen: dict[int, int] = {}
    for r in problem.robots:
        d = local_decision(r.robot_id, cut_view(problem, r.robot_id, radius), h, epsilon)
        x.update(d.x)
        chosen[r.robot_id] = d.chosen
    return LocalRun(x=x, chosen=chosen, rounds=radius)


@dataclass(frozen=True, slots=True, kw_only=True)
class LocalSolver:
    """The h-layer local algorithm, every robot on its own view (registry name ``"local"``)."""

    h: int = 2
    epsilon: float = 0.1

    def __post_init__(self) -> None:
        if self.h < 1:
            raise TrackingError(f"h must be >= 1, got {self.h}")
        if not self.epsilon > 0:
            raise TrackingError(f"epsilon must be > 0, got {self.epsilon}")

    def solve(self, problem: TrackingProblem) -> TrackingSolution:
        """Run every robot's local decision."""
        t0 = time.perf_counter()
        run = run_local(problem, self.h, self.epsilon)
        return solution_of(problem, run.chosen, t0, rounds=run.rounds, fractional=run.x)


def local_solver(options: SolverOptions) -> LocalSolver:
    """The registry's factory: ``h`` layers and grid step ``epsilon``."""
    return LocalSolver(h=options.h, epsilon=options.epsilon)
