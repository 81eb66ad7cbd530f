"""The extension point of the watchman solvers: one Protocol, one factory signature.

Every solver of the family (exact MILP, symmetric branch and cut, OR-Tools routing,
Noon–Bean, brute force) is a class with ``solve(instance) -> GtspSolution``; the registry
(:mod:`coordinator.watchman.registry`) maps a name to a :data:`SolverFactory` that builds
one from a time limit and a size hint. A new strategy is a new class and one registry entry.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from coordinator.watchman.gtsp import GtspInstance, GtspSolution

__all__ = ["GtspSolver", "SolverFactory"]


class GtspSolver(Protocol):
    """A strategy that solves a :class:`GtspInstance`."""

    def solve(self, instance: GtspInstance) -> GtspSolution:
        """Return routes that cover every cluster."""
        ...


#: Builds a solver from ``(time_limit_s, size_hint)``; ``size_hint`` is the number of
#: vertices of the instances it will see (roughly), for solvers that divide their time.
SolverFactory = Callable[[float, int], GtspSolver]
