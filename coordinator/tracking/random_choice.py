"""The random baseline of thesis Fig. 3.4: each robot picks a primitive uniformly."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from coordinator.tracking.model import TrackingProblem
from coordinator.tracking.solver import SolverOptions, TrackingSolution, solution_of

__all__ = ["RandomSolver", "random_choice", "random_solver"]


def random_choice(problem: TrackingProblem, rng: np.random.Generator) -> dict[int, int]:
    """Each robot, in id order, picks one of its primitives uniformly at random."""
    return {
        r.robot_id: r.primitives[int(rng.integers(len(r.primitives)))].primitive_id
        for r in problem.robots
    }


@dataclass(frozen=True, slots=True, kw_only=True)
class RandomSolver:
    """Uniformly random primitive per robot from an injected generator (``"random"``)."""

    rng: np.random.Generator

    def solve(self, problem: TrackingProblem) -> TrackingSolution:
        """Random choice; consecutive solves draw on from the same generator."""
        t0 = time.perf_counter()
        return solution_of(problem, random_choice(problem, self.rng), t0)


def random_solver(options: SolverOptions) -> RandomSolver:
    """The registry's factory: a generator seeded with ``options.seed``."""
    return RandomSolver(rng=np.random.default_rng(options.seed))
