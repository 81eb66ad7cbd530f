"""The brute-force optimum of WINNERTAKESALL (Eq. 3.2), the oracle for small problems."""

from __future__ import annotations

import itertools
import math

from coordinator.tracking.errors import TrackingError
from coordinator.tracking.model import TrackingProblem, wta_objective

__all__ = ["exhaustive"]


def exhaustive(problem: TrackingProblem, limit: int = 200_000) -> tuple[dict[int, int], float]:
    """The best choice and its value over every combination of one primitive per robot."""
    sizes = [len(r.primitives) for r in problem.robots]
    if math.prod(sizes) > limit:
        raise TrackingError(f"{math.prod(sizes)} combinations exceed the limit {limit}")
    best_val, best_choice = -1.0, {}
    for combo in itertools.product(*(r.primitives for r in problem.robots)):
        choice = {r.robot_id: p.primitive_id for r, p in zip(problem.robots, combo, strict=True)}
        val = wta_objective(problem, choice)
        if val > best_val:
            best_val, best_choice = val, choice
    return best_choice, best_val
