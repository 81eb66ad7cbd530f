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

__all__ = ["LOCAL_STALL", "SEED_STALL", "ExactSolver", "exact_solver"]

#: PyVRP iterations without a better tour after which the exact solver's seed stops.
SEED_STALL = 500
#: Idle kicks after which the seed's GTSP local search stops.
LOCAL_STALL = 50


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

    ``time_limit_s`` is the wall time of the whole solve, the seed included. ``size_hint``
    (number of GTSP vertices, roughly) caps the seed search: the heuristic
    (:class:`HeuristicSolver`, no LP bound) for up to 0.02 s per vertex (at most a tenth
    of the limit), stopping once PyVRP has gone ``SEED_STALL`` iterations without a better
    tour; then, on symmetric single-tour instances, the GTSP local search
    (``GtspLocalSearch``) for up to 0.005 s per vertex (at most a twentieth of the limit),
    stopping after ``LOCAL_STALL`` idle kicks. On 40d198 (seeds 0-5) PyVRP then stops after
    0.1-0.4 s, sometimes 1% above the optimum, and the local search brings every one of
    them to the optimum 10557 in about 0.2 s more: the seed costs about half a second of
    the ten, against about three before.
    """
    seed_s = min(time_limit_s / 10, max(0.1, 0.02 * size_hint))
    local_s = min(time_limit_s / 20, max(0.05, 0.005 * size_hint))
    seed = GtspLocalSearch(
        seed=HeuristicSolver(time_limit_s=seed_s, bound_fraction=0.0, max_stall=SEED_STALL),
        time_limit_s=local_s,
        max_stall=LOCAL_STALL,
        rng=np.random.default_rng(0),
    )
    return ExactSolver(
        general=MilpSolver(time_limit_s=time_limit_s, warm_start=seed),
        symmetric=SymmetricGtspSolver(time_limit_s=time_limit_s, warm_start=seed),
    )
