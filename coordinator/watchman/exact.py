"""The exact solver of record: symmetric branch and cut where it applies, else the MILP.

``make_solver("exact")`` builds this. Both parts prove optimality (or report a gap at the
time limit) and start from the same warm start: the heuristic's PyVRP search (OR-Tools beside
it where clusters overlap), improved by the GTSP local search on symmetric single tours.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coordinator.watchman.gtsp import GtspInstance, GtspSolution
from coordinator.watchman.gtsp_local import GtspLocalSearch
from coordinator.watchman.gtsp_sym import SymmetricGtspSolver, symmetric_applicable
from coordinator.watchman.milp import MilpSolver
from coordinator.watchman.pyvrp_solver import HeuristicSolver
from coordinator.watchman.solver import GtspSolver

__all__ = ["ExactSolver", "exact_solver"]


@dataclass(frozen=True, slots=True, kw_only=True)
class ExactSolver:
    """The exact solver: the symmetric fast path where it applies, else the general MILP.

    Attributes:
        general: solver for every instance (depots, robots, overlaps, asymmetric costs).
        symmetric: solver for symmetric closed tours with exactly one vertex per cluster.
    """

    general: GtspSolver
    symmetric: GtspSolver

    def solve(self, instance: GtspInstance) -> GtspSolution:
        """Solve with the solver that fits ``instance``."""
        if symmetric_applicable(instance):
            return self.symmetric.solve(instance)
        return self.general.solve(instance)


def exact_solver(time_limit_s: float, size_hint: int) -> ExactSolver:
    """HiGHS branch and cut seeded by the heuristic (the registry's ``"exact"``).

    ``size_hint`` (number of GTSP vertices, roughly) sets the seed search time: the
    heuristic (:class:`HeuristicSolver`, no LP bound) for 0.02 s per vertex (at most a tenth
    of the limit), then, on symmetric single-tour
    instances, the GTSP local search (``GtspLocalSearch``) for up to 0.01 s per vertex (at
    most a fifth of the limit; it stops earlier once it stalls).
    """
    seed_s = min(time_limit_s / 10, max(0.1, 0.02 * size_hint))
    local_s = min(time_limit_s / 5, max(0.1, 0.01 * size_hint))
    seed = GtspLocalSearch(
        seed=HeuristicSolver(time_limit_s=seed_s, bound_fraction=0.0),
        time_limit_s=local_s,
        rng=np.random.default_rng(0),
    )
    return ExactSolver(
        general=MilpSolver(time_limit_s=time_limit_s, warm_start=seed),
        symmetric=SymmetricGtspSolver(time_limit_s=time_limit_s, warm_start=seed),
    )
