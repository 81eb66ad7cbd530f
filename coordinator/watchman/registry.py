"""The watchman solver registry: the one name -> factory map of the solver family.

The CLI (``--solver`` choices), the experiments (Table 2.1's methods) and the tests (every
solver against the brute-force oracle) all read :data:`SOLVERS`; adding a solver is one
module with a :class:`~coordinator.watchman.solver.GtspSolver` and one entry here.
"""

from __future__ import annotations

from coordinator.errors import WatchmanError
from coordinator.watchman.brute import brute_force_solver
from coordinator.watchman.exact import exact_solver
from coordinator.watchman.noon_bean_solver import noon_bean, routing_tsp
from coordinator.watchman.pyvrp_solver import heuristic_solver
from coordinator.watchman.solver import GtspSolver, SolverFactory

__all__ = ["SOLVERS", "make_solver"]

#: Every watchman solver by name. ``exact``: HiGHS branch and cut (symmetric fast path on
#: GTSPLIB-like tours) seeded by the heuristic; ``heuristic``: PyVRP's iterated local search
#: (with OR-Tools beside it where clusters overlap, see ``HeuristicSolver``);
#: ``noon-bean``: the thesis's route (§2.4), the Noon–Bean ATSP solved by OR-Tools;
#: ``brute-force``: enumeration, the oracle for instances of at most 7 vertices.
SOLVERS: dict[str, SolverFactory] = {
    "exact": exact_solver,
    "heuristic": heuristic_solver,
    "noon-bean": noon_bean(routing_tsp),
    "brute-force": brute_force_solver,
}


def make_solver(kind: str, time_limit_s: float, size_hint: int = 50) -> GtspSolver:
    """The solver registered under ``kind`` (see :data:`SOLVERS`).

    Args:
        kind: a key of :data:`SOLVERS`.
        time_limit_s: the solver's time limit.
        size_hint: number of GTSP vertices, roughly; sets the exact solver's seed time.

    Raises:
        WatchmanError: ``kind`` is not registered (the message lists the names).
    """
    factory = SOLVERS.get(kind)
    if factory is None:
        raise WatchmanError(f"solver must be one of {tuple(SOLVERS)}, got {kind!r}")
    return factory(time_limit_s, size_hint)
