"""Brute-force oracle for tiny allocation problems: enumerate every allotment, keep the best.

Independent of both IP builds: it enumerates each agent's options (no goal, any goal it may
take, for an active MAV rejoining any UGV), keeps the allotments that
:func:`~coordinator.allocation_outcome.violations` accepts and scores them with Eq. 6.
Exponential: meant for tests on a handful of agents and goals.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from coordinator.allocation_outcome import Allocation, finish_allocation, violations
from coordinator.allocation_problem import AllocationError, AllocationProblem
from coordinator.allocation_terms import ProblemTerms, problem_terms

__all__ = ["MAX_ALLOTMENTS", "brute_force_allocation"]

#: Refuse problems with more candidate allotments than this (before any pruning).
MAX_ALLOTMENTS = 500_000

#: One agent's option: ("goal", goal index), ("recall", UGV index) or ("none", -1).
_Option = tuple[str, int]


def brute_force_allocation(
    problem: AllocationProblem, *, visibility: bool = True, separation: bool = True
) -> Allocation:
    """The feasible allotment with the largest Eq. 6 objective (first found on ties)."""
    t = problem_terms(problem)
    if not separation:
        t = _without_pairs(problem)
    ids = problem.robot_ids
    options: list[list[_Option]] = []
    for i in range(len(ids)):
        mine: list[_Option] = [("none", -1)]
        mine += [("goal", int(g)) for g in np.flatnonzero(t.allowed[i])]
        mine += [("recall", int(k)) for k in np.flatnonzero(t.recall_allowed[:, i])]
        options.append(mine)
    count = math.prod(len(o) for o in options)
    if count > MAX_ALLOTMENTS:
        raise AllocationError(
            f"brute force would enumerate {count} allotments (> {MAX_ALLOTMENTS}); "
            "use a smaller problem"
        )
    best: Allocation | None = None
    for combo in itertools.product(*options):
        goals = [g for kind, g in combo if kind == "goal"]
        if len(set(goals)) != len(goals):
            continue
        goal_of: dict[str, int | None] = {
            ids[i]: (g if kind == "goal" else None) for i, (kind, g) in enumerate(combo)
        }
        recall = {ids[i]: ids[k] for i, (kind, k) in enumerate(combo) if kind == "recall"}
        candidate = finish_allocation(problem, goal_of, recall, terms=t)
        if best is not None and candidate.objective <= best.objective:
            continue
        if violations(problem, candidate, visibility=visibility, terms=t):
            continue
        best = candidate
    if best is None:  # the empty allotment is always feasible; kept for the type checker
        raise AllocationError("no feasible allotment found")
    return best


def _without_pairs(problem: AllocationProblem) -> ProblemTerms:
    return dataclasses.replace(problem_terms(problem), close_pairs=np.zeros((0, 2), dtype=np.intp))
