"""Frontier allocation: the :class:`Allocator` extension point, the nearest baseline, the registry.

An allocator sees agents, candidate goals and the path cost of every agent to every goal
(:class:`~coordinator.allocation_problem.AllocationProblem`, which also carries the
heterogeneous terms of Dewan et al. 2013 §III-C) and returns at most one goal per agent.
Registered allocators (:data:`ALLOCATORS`):

* ``"ip"``: the 0-1 integer program of Eq. 6–8 (:class:`coordinator.ip.IpAllocator`);
* ``"incremental"``: best agent-goal pair first, repeated (:mod:`coordinator.incremental`);
* ``"nearest"``: every agent its closest goal of its kind, uncoordinated.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from coordinator.allocation_outcome import (
    Allocation,
    finish_allocation,
    objective_value,
    violations,
)
from coordinator.allocation_problem import (
    GOAL_KINDS,
    MAV_STATES,
    AllocationError,
    AllocationProblem,
    Goal,
)
from coordinator.allocation_terms import ProblemTerms, problem_terms
from coordinator.incremental import IncrementalAllocator
from coordinator.ip import IpAllocator

__all__ = [
    "ALLOCATORS",
    "GOAL_KINDS",
    "MAV_STATES",
    "Allocation",
    "AllocationError",
    "AllocationProblem",
    "Allocator",
    "Goal",
    "IncrementalAllocator",
    "IpAllocator",
    "NearestAllocator",
    "ProblemTerms",
    "finish_allocation",
    "make_allocator",
    "objective_value",
    "problem_terms",
    "violations",
]


class Allocator(Protocol):
    """Assigns goals to robots."""

    name: str

    def allocate(self, problem: AllocationProblem) -> Allocation:
        """Choose at most one goal per robot."""
        ...


class NearestAllocator:
    """Each robot independently takes its closest reachable goal (explore_lite's baseline).

    Robots do not coordinate, so two robots may head for the same frontier, and the
    constraints of Eq. 7 (visibility) and the minimum distance are ignored. A UGV takes UGV
    goals and a MAV MAV goals; a passive MAV that gets a goal is launched by the UGV it
    follows. Ties go to the goal listed first, which keeps runs reproducible.
    """

    name = "nearest"
    #: It ranks by distance alone: planners need not compute V(j) for it.
    uses_utility = False

    def allocate(self, problem: AllocationProblem) -> Allocation:
        """Pick the row-wise minimum of the cost matrix over the goals of the robot's kind."""
        terms = problem_terms(problem)
        costs = np.where(terms.allowed, problem.costs_m, np.inf)
        goal_of: dict[str, int | None] = {}
        for row, robot in enumerate(problem.robot_ids):
            if costs.shape[1] == 0 or not bool(np.isfinite(costs[row]).any()):
                goal_of[robot] = None
            else:
                goal_of[robot] = int(np.argmin(costs[row]))
        return finish_allocation(problem, goal_of, terms=terms)


ALLOCATORS: dict[str, Callable[[], Allocator]] = {
    "ip": IpAllocator,
    "incremental": IncrementalAllocator,
    "nearest": NearestAllocator,
}


def make_allocator(name: str) -> Allocator:
    """The allocator registered under ``name``."""
    if name not in ALLOCATORS:
        raise AllocationError(f"unknown allocator {name!r}; choose one of {sorted(ALLOCATORS)}")
    return ALLOCATORS[name]()
