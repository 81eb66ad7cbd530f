"""The multi-robot generalized TSP that every watchman solver works on.

Thesis ch. 2, §2.4: a watchman instance becomes a GTSP whose clusters ``C_i`` are the
viewpoints that see target ``i``; a solution is one route per robot such that at least one
vertex of every cluster is visited. Clusters may overlap. Routes start at a start depot and
end at a finish depot; GTSPLIB instances instead have a single closed tour and no depots.

Vertices are ``0..n-1``. Robot ``r`` leaves start depot ``r``; the finish depot it ends at is
fixed (``Pairing.FIXED``: robot ``r`` ends at finish ``r``) or free (``Pairing.FREE``: the
finish depots are matched to robots by the solver, each used by exactly one robot).
"""

from __future__ import annotations

import enum
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from coordinator.errors import WatchmanError

FloatArray = NDArray[np.float64]


class Pairing(enum.Enum):
    """How finish depots are matched to robots."""

    FIXED = "fixed"
    FREE = "free"


def _check_matrix(name: str, a: FloatArray, shape: tuple[int, int]) -> None:
    if a.shape != shape:
        raise WatchmanError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)) or np.any(a < 0):
        raise WatchmanError(f"{name} must hold finite costs >= 0; fix the distances")


@dataclass(frozen=True, slots=True, kw_only=True)
class DepotCosts:
    """Costs to and from the robots' depots, validated together (thesis §2.4 step 5).

    Attributes:
        start: ``m x n`` cost from start depot ``r`` to vertex ``v``.
        finish: ``n x m`` cost from vertex ``v`` to finish depot ``q``.
        direct: ``m x m`` cost of an empty route from start ``r`` to finish ``q``.
    """

    start: FloatArray
    finish: FloatArray
    direct: FloatArray

    def __post_init__(self) -> None:
        if self.start.ndim != 2 or self.start.shape[0] < 1:
            raise WatchmanError(
                f"start must be an m x n matrix with m >= 1 robots, got shape {self.start.shape}"
            )
        m, n = self.start.shape
        _check_matrix("start", self.start, (m, n))
        _check_matrix("finish", self.finish, (n, m))
        _check_matrix("direct", self.direct, (m, m))

    @property
    def m(self) -> int:
        """Number of robots (start depots)."""
        return int(self.start.shape[0])

    @property
    def n(self) -> int:
        """Number of vertices the costs reach."""
        return int(self.start.shape[1])


@dataclass(frozen=True, slots=True, kw_only=True)
class GtspInstance:
    """A (multi-robot) GTSP.

    Attributes:
        distance: ``n x n`` travel cost between vertices (may be asymmetric).
        clusters: vertex sets; each must be visited at least once (exactly once if
            ``exactly_one``).
        depots: the robots' depot costs, or ``None`` for a closed single tour without
            depots (GTSPLIB).
        pairing: whether robot ``r`` must end at finish ``r`` or at any unused finish.
        exactly_one: visit exactly one vertex per cluster (GTSPLIB; clusters disjoint).
    """

    distance: FloatArray
    clusters: tuple[tuple[int, ...], ...]
    depots: DepotCosts | None = None
    pairing: Pairing = Pairing.FREE
    exactly_one: bool = False

    def __post_init__(self) -> None:
        n = self.distance.shape[0] if self.distance.ndim == 2 else -1
        _check_matrix("distance", self.distance, (n, n))
        if n == 0:
            raise WatchmanError("a GTSP needs at least one vertex")
        if not self.clusters:
            raise WatchmanError("a GTSP needs at least one cluster")
        for k, c in enumerate(self.clusters):
            if not c:
                raise WatchmanError(f"cluster {k} is empty: no vertex can cover it")
            if any(not 0 <= v < n for v in c):
                raise WatchmanError(f"cluster {k} names a vertex outside 0..{n - 1}")
        if self.exactly_one:
            flat = [v for c in self.clusters for v in c]
            if len(flat) != len(set(flat)):
                raise WatchmanError("exactly_one needs disjoint clusters")
        if self.depots is not None and self.depots.n != n:
            raise WatchmanError(
                f"the depot costs reach {self.depots.n} vertices, the distance matrix has {n}"
            )

    @property
    def n(self) -> int:
        """Number of vertices."""
        return int(self.distance.shape[0])

    @property
    def closed(self) -> bool:
        """Whether this is a single closed tour without depots."""
        return self.depots is None

    @property
    def m(self) -> int:
        """Number of robots (1 for a closed tour)."""
        return 1 if self.depots is None else self.depots.m


#: Relative difference below which a lower bound closes the gap (a proof of optimality).
_CLOSED = 1e-9


@dataclass(frozen=True, slots=True, kw_only=True)
class GtspSolution:
    """Routes and the evidence about their quality.

    Attributes:
        routes: vertex sequence of each robot (for a closed tour, one cyclic sequence).
        finishes: finish depot of each robot (empty for a closed tour).
        cost: total length of the routes, from the real (unscaled) costs.
        lower_bound: proven lower bound on the optimum (``0`` if none).
        proven_optimal: the solver proved ``cost`` optimal (to its tolerance).
        solve_time_s: wall time spent.
        time_to_best_s: wall time at which the returned routes were found (``None``: the
            solver does not report it).
        rounding_error_bound: worst-case effect of integer scaling on the optimality of
            ``cost`` (0 when the solver works on the real costs).
        solver: name of the solver that returned the routes (and proved their bound).
        found_by: name of the solver that produced the routes, when another solver ran
            inside it (an exact solver's warm start); empty when it is ``solver`` itself.
        nodes: size of the problem the solver searched: the GTSP's vertices, or the ATSP's
            nodes after a reduction (0: not reported).
    """

    routes: tuple[tuple[int, ...], ...]
    finishes: tuple[int, ...]
    cost: float
    lower_bound: float = 0.0
    proven_optimal: bool = False
    solve_time_s: float = 0.0
    time_to_best_s: float | None = None
    rounding_error_bound: float = 0.0
    solver: str = field(default="")
    found_by: str = ""
    nodes: int = 0

    def __post_init__(self) -> None:
        if not math.isfinite(self.cost) or self.cost < 0:
            raise WatchmanError(f"cost must be finite and >= 0, got {self.cost}")
        if not math.isfinite(self.lower_bound):
            raise WatchmanError(f"lower_bound must be finite, got {self.lower_bound}")
        if self.lower_bound > 0 and self.cost - self.lower_bound <= _CLOSED * self.cost:
            # A bound that meets the cost is a proof, whatever the solver said.
            object.__setattr__(self, "proven_optimal", True)

    @property
    def producer(self) -> str:
        """The solver that produced the routes (``found_by``, else ``solver``)."""
        return self.found_by or self.solver

    @property
    def has_bound(self) -> bool:
        """Whether the solver proved a lower bound (a proof counts; ``lower_bound`` 0 does not)."""
        return self.proven_optimal or self.lower_bound > 0

    @property
    def gap(self) -> float:
        """Relative optimality gap ``(cost - lower_bound) / cost`` (0 when proven)."""
        if self.proven_optimal or self.cost <= 0:
            return 0.0
        return max(0.0, (self.cost - self.lower_bound) / self.cost)


def route_cost(
    instance: GtspInstance, routes: Sequence[Sequence[int]], finishes: Sequence[int]
) -> float:
    """Total length of ``routes`` (robot ``r`` from start ``r`` to ``finishes[r]``)."""
    d, depots = instance.distance, instance.depots
    if depots is None:
        (tour,) = routes
        return float(sum(d[tour[k], tour[(k + 1) % len(tour)]] for k in range(len(tour))))
    total = 0.0
    for r, (route, q) in enumerate(zip(routes, finishes, strict=True)):
        if not route:
            total += float(depots.direct[r, q])
            continue
        total += float(depots.start[r, route[0]])
        total += float(sum(d[a, b] for a, b in itertools.pairwise(route)))
        total += float(depots.finish[route[-1], q])
    return total


def check_solution(
    instance: GtspInstance, routes: Sequence[Sequence[int]], finishes: Sequence[int]
) -> None:
    """Raise :class:`WatchmanError` unless the routes form a feasible solution."""
    if len(routes) != instance.m:
        raise WatchmanError(f"expected {instance.m} routes, got {len(routes)}")
    visited = [v for route in routes for v in route]
    if len(visited) != len(set(visited)):
        raise WatchmanError("a vertex is visited twice")
    seen = set(visited)
    for k, c in enumerate(instance.clusters):
        hits = len(seen.intersection(c))
        if hits == 0 or (instance.exactly_one and hits != 1):
            raise WatchmanError(f"cluster {k} is visited {hits} times")
    if instance.closed:
        return
    if len(finishes) != instance.m or sorted(finishes) != list(range(instance.m)):
        raise WatchmanError(f"finishes must be a permutation of 0..{instance.m - 1}")
    if instance.pairing is Pairing.FIXED and list(finishes) != list(range(instance.m)):
        raise WatchmanError("with fixed pairing robot r must end at finish r")


def shortcut(route: Sequence[int]) -> tuple[int, ...]:
    """Drop repeated visits (keep the first); never longer under the triangle inequality."""
    out: list[int] = []
    for v in route:
        if v not in out:
            out.append(v)
    return tuple(out)


def single_vertex_tour(instance: GtspInstance) -> GtspSolution | None:
    """For a closed tour: the zero-length tour at a vertex that covers every cluster."""
    if not instance.closed:
        return None
    for v in range(instance.n):
        if all(v in c for c in instance.clusters):
            return GtspSolution(routes=((v,),), finishes=(), cost=float(instance.distance[v, v]))
    return None


def shortcut_routes(routes: Sequence[Sequence[int]]) -> tuple[tuple[int, ...], ...]:
    """Shortcut repeated vertices within and across routes (the first visit is kept).

    Coverage is unchanged (every vertex stays visited) and, under the triangle inequality
    that the metric completion guarantees, no route gets longer.
    """
    seen: set[int] = set()
    out = []
    for route in routes:
        kept = [v for v in shortcut(route) if v not in seen]
        seen.update(kept)
        out.append(tuple(kept))
    return tuple(out)
