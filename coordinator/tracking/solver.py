"""The extension point of the tracking solvers: one Protocol, one solution, one factory.

Every solver of the family (optimal MILP, greedy, random, the BOTTLENECK LP, the local
algorithm) is a class with ``solve(problem) -> TrackingSolution``; the registry
(:mod:`coordinator.tracking.registry`) maps a name to a :data:`SolverFactory` that builds
one from :class:`SolverOptions`. A new strategy is a new module and one registry entry.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from coordinator.tracking.errors import TrackingError
from coordinator.tracking.model import TrackingProblem, covered_targets, wta_objective

__all__ = ["SolverFactory", "SolverOptions", "TrackingSolution", "TrackingSolver", "solution_of"]


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackingSolution:
    """One primitive per robot, with its Eq. 3.2 value and how it was obtained.

    ``rounds`` counts synchronous communication rounds between robots (0 for the
    centralized solvers); ``fractional`` holds the fractional x of ``lp`` and ``local``;
    ``bytes_sent`` and ``bytes_received`` are the payload bytes the robots put on and took
    off a bus for this solve (re-sends included; 0 for solvers that exchange no messages).
    """

    chosen: dict[int, int]
    objective: float
    covered: int
    solve_time_s: float
    rounds: int
    proven_optimal: bool
    fractional: dict[int, float] = field(default_factory=dict)
    bytes_sent: int = 0
    bytes_received: int = 0

    def __post_init__(self) -> None:
        if self.rounds < 0 or self.solve_time_s < 0:
            raise TrackingError("rounds and solve_time_s must be >= 0")
        if self.bytes_sent < 0 or self.bytes_received < 0:
            raise TrackingError("bytes_sent and bytes_received must be >= 0")

    def to_dict(self) -> dict[str, Any]:
        """The ``track-solve`` summary: covered, objective, chosen (robot id as text ->
        primitive id), solve_time_s, rounds, proven_optimal (field names are interface)."""
        return {
            "covered": self.covered,
            "objective": self.objective,
            "chosen": {str(r): p for r, p in sorted(self.chosen.items())},
            "solve_time_s": self.solve_time_s,
            "rounds": self.rounds,
            "proven_optimal": self.proven_optimal,
        }


class TrackingSolver(Protocol):
    """Chooses one primitive per robot."""

    def solve(self, problem: TrackingProblem) -> TrackingSolution:
        """Return a choice for every robot of ``problem``."""
        ...


@dataclass(frozen=True, slots=True, kw_only=True)
class SolverOptions:
    """What a solver may be built from; each solver reads only the fields it needs.

    Attributes:
        h: Layers of the local algorithm (its rounds are 3 h).
        epsilon: Grid step of the local algorithm's estimates.
        seed: Seed of the random baseline's generator.

    The solvers that use ``h`` and ``epsilon`` check them, so a value a solver ignores
    never stops it (``--algorithm greedy --h 0`` runs, as it always has).
    """

    h: int = 2
    epsilon: float = 0.1
    seed: int = 0


#: Builds a solver from its options; one per registry entry.
SolverFactory = Callable[[SolverOptions], TrackingSolver]


def solution_of(
    problem: TrackingProblem,
    chosen: dict[int, int],
    t0: float,
    *,
    rounds: int = 0,
    proven: bool = False,
    fractional: dict[int, float] | None = None,
) -> TrackingSolution:
    """Check ``chosen`` (Eq. 3.1: one own primitive per robot) and score it (Eq. 3.2).

    ``t0`` is the ``time.perf_counter()`` reading taken when the solve started.
    """
    problem.validate_choice(chosen)
    return TrackingSolution(
        chosen=chosen,
        objective=wta_objective(problem, chosen),
        covered=covered_targets(problem, chosen),
        solve_time_s=time.perf_counter() - t0,
        rounds=rounds,
        proven_optimal=proven,
        fractional=fractional or {},
    )
