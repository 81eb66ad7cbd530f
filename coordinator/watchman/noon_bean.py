"""Multi-robot GTSP -> asymmetric TSP: the modified Noon–Bean reduction of thesis §2.4.

Steps 3–5 of §2.4 on a :class:`GtspInstance` (steps 1–2 are ``metric.reduce_to_gtsp``):

3. I-N step: one copy ``(v, C)`` of every vertex ``v`` per cluster ``C`` containing it, so
   the copies form disjoint clusters; copies of the same vertex are joined at cost 0
   ("intranode–intercluster" edges), copies of different vertices at their distance.
4. Each cluster's copies get a zero-cost intracluster cycle; every edge leaving a copy is
   moved to the copy's predecessor on that cycle ("tail shifting"), and a penalty ``β`` is
   added to every edge entering a cluster.
5. Depots: start nodes ``s_r`` and finish nodes ``f_q``; ``s_r -> (w, C)`` costs the
   depot distance plus ``β``, the tail-shifted ``(v, C) -> f_q`` costs the distance, and
   ``f_q -> s_r`` costs 0, so the ATSP tour alternates start and finish depots and splits
   into ``m`` routes (§2.4, correctness paragraph). ``s_r -> f_q`` is an empty route and
   costs the depot-to-depot distance (the thesis gives 0 there, which would let an idle
   robot change depot for free under INTERCHANGEABLEDEPOTS).

The ``α`` penalty of §2.4 step 3 is NOT used by default. The thesis adds ``α`` (larger
than any tour) to every edge between copies of different vertices. A tour pays it once per
distinct viewpoint stop, so the ATSP then minimises, first, the number of viewpoint stops
and only second the length: it prefers one far viewpoint that sees two targets to two close
ones. :func:`build_atsp` with ``thesis_alpha=True`` uses the thesis's formula for ``α`` and
reproduces this (a test shows the 8x longer tour it returns). Without ``α``, a tour that
visits each cluster contiguously costs ``k·β`` plus exactly the length of the robots' walks,
and a tour that splits a cluster pays ``β`` at least once more. So with ``β`` above the
optimal length (we use one more than the cost of an arbitrary feasible solution, as the
thesis's footnote 3 does for its bound) the ATSP optimum is the minimum total length.

Costs are scaled to integers: ``round(cost * scale)``. Each edge is off by at most
``0.5 / scale``, so a tour of ``E`` edges is within ``E / (2·scale)`` of its real length and
the decoded optimum within ``E / scale`` of the true optimum (reported as
``rounding_error_bound``).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse.csgraph import minimum_spanning_tree

from coordinator.errors import WatchmanError
from coordinator.watchman.gtsp import GtspInstance, Pairing, shortcut, shortcut_routes

IntArray = NDArray[np.int64]


@dataclass(frozen=True, slots=True, kw_only=True)
class AtspReduction:
    """An ATSP built from a GTSP, with what is needed to decode its tours.

    Attributes:
        cost: ``N x N`` integer costs; ``forbidden`` marks edges that do not exist.
        forbidden: cost of a missing edge (larger than any tour without one).
        beta: the cluster-entry penalty ``β``.
        alpha: the thesis's ``α`` (0 unless ``thesis_alpha``).
        scale: cost units per unit of length.
        copies: ``(vertex, cluster)`` of each copy node ``0..len(copies)-1``.
        m: number of robots; depot nodes follow the copies (starts, then finishes).
        clusters: number of clusters ``k``.
    """

    cost: IntArray
    forbidden: int
    beta: int
    alpha: int
    scale: float
    copies: tuple[tuple[int, int], ...]
    m: int
    clusters: int

    @property
    def rounding_error_bound(self) -> float:
        """Worst-case length error of a decoded optimum caused by integer scaling."""
        return float(self.cost.shape[0]) / self.scale


def build_atsp(
    instance: GtspInstance, *, scale: float = 1.0, thesis_alpha: bool = False
) -> AtspReduction:
    """The ATSP of thesis §2.4 steps 3–5 (``α`` omitted unless ``thesis_alpha``)."""
    if not scale > 0:
        raise WatchmanError(f"scale must be > 0, got {scale}")
    if not instance.closed and instance.pairing is Pairing.FIXED:
        raise WatchmanError(
            "the Noon–Bean reduction covers SAMEDEPOT, SAMEFINISHDEPOT and "
            "INTERCHANGEABLEDEPOTS; robots bound to their own depots need the MILP solver"
        )
    m = 0 if instance.closed else instance.m
    copies = tuple((v, k) for k, c in enumerate(instance.clusters) for v in c)
    nc = len(copies)
    size = nc + 2 * m
    first = np.cumsum([0, *(len(c) for c in instance.clusters)])
    pred = [0] * nc  # predecessor of each copy on its cluster's cycle
    for k, c in enumerate(instance.clusters):
        for j in range(len(c)):
            pred[first[k] + j] = int(first[k] + (j - 1) % len(c))
    d = np.rint(instance.distance * scale).astype(np.int64)
    cv = np.asarray([v for v, _ in copies])
    ck = np.asarray([k for _, k in copies])
    inter = d[np.ix_(cv, cv)]  # copies of one vertex are 0 apart: d[v, v] = 0
    different = cv[:, None] != cv[None, :]
    alpha = 0
    if thesis_alpha:
        alpha = _thesis_alpha(instance, d, scale)
        inter = inter + alpha * different
    start = finish = direct = np.zeros((0, 0), dtype=np.int64)
    depots = instance.depots
    if depots is not None:
        start = np.rint(depots.start[:, cv] * scale).astype(np.int64) + alpha
        finish = np.rint(depots.finish[cv, :] * scale).astype(np.int64)
        direct = np.rint(depots.direct * scale).astype(np.int64)
    # β exceeds the (α-augmented) cost of one feasible solution, hence of the optimum.
    upper = _arbitrary_tour_cost(instance, d, scale) + alpha * (len(instance.clusters) + 1)
    beta = int(upper) + 1
    cost = np.full((size, size), -1, dtype=np.int64)
    for a in range(nc):
        # Intracluster cycle: pred(a) -> a at cost 0 (thesis: marked -1, then set to 0).
        cost[pred[a], a] = 0
        # Leaving copy a, tail-shifted to pred(a), entering another cluster: + β.
        other = np.flatnonzero(ck != ck[a])
        cost[pred[a], other] = inter[a, other] + beta
        if m:
            cost[pred[a], nc + m : nc + 2 * m] = finish[a]
    if m:
        for r in range(m):
            cost[nc + r, :nc] = start[r] + beta
            cost[nc + r, nc + m : nc + 2 * m] = direct[r]
            cost[nc + m : nc + 2 * m, nc + r] = 0
    # A missing edge costs more than any tour made of existing edges.
    forbidden = (int(cost.max()) + 1) * (size + 1)
    cost[cost < 0] = forbidden
    return AtspReduction(
        cost=cost,
        forbidden=forbidden,
        beta=beta,
        alpha=alpha,
        scale=scale,
        copies=copies,
        m=m,
        clusters=len(instance.clusters),
    )


def _thesis_alpha(instance: GtspInstance, d: IntArray, scale: float) -> int:
    """§2.4 step 5: ``α = 2·cost(MST of G^cr) + 2m·max cost in E^i`` (scaled)."""
    sym = np.maximum(d, d.T).astype(np.float64)
    mst = float(minimum_spanning_tree(sym).sum())
    if instance.depots is None:
        return round(2 * mst) + 1
    return round(2 * mst + 2 * instance.m * float(instance.depots.finish.max()) * scale) + 1


def _arbitrary_tour_cost(instance: GtspInstance, d: IntArray, scale: float) -> int:
    """Scaled cost of robot 0 visiting the first vertex of every cluster in order."""
    seq = shortcut([c[0] for c in instance.clusters])
    total = int(sum(d[a, b] for a, b in itertools.pairwise(seq)))
    depots = instance.depots
    if depots is None:
        return total + int(d[seq[-1], seq[0]])
    total += round(depots.start[0, seq[0]] * scale)
    total += round(depots.finish[seq[-1], 0] * scale)
    total += sum(round(depots.direct[r, r] * scale) for r in range(1, instance.m))
    return int(total + len(seq) + instance.m)  # + rounding slack


def decode_tour(
    red: AtspReduction, tour: list[int]
) -> tuple[tuple[tuple[int, ...], ...], tuple[int, ...]]:
    """Routes (GTSP vertices per robot) and finish depots from an ATSP tour.

    The vertex chosen for a cluster is the copy through which the tour enters it.
    """
    n_nodes = red.cost.shape[0]
    if sorted(tour) != list(range(n_nodes)):
        raise WatchmanError("an ATSP tour must visit every node exactly once")
    for a, b in zip(tour, [*tour[1:], tour[0]], strict=True):
        if red.cost[a, b] >= red.forbidden:
            raise WatchmanError(f"the ATSP tour uses the missing edge {a}->{b}")
    nc, m = len(red.copies), red.m
    if m == 0:
        k0 = tour.index(min(range(nc), key=lambda a: (red.copies[a][1], a)))
        rot = tour[k0:] + tour[:k0]
        # Start the walk at a cluster boundary so the first copy is an entry (with a single
        # cluster there is no boundary and any copy will do).
        for _ in range(len(rot)):
            if red.copies[rot[-1]][1] != red.copies[rot[0]][1]:
                break
            rot = rot[-1:] + rot[:-1]
        return shortcut_routes([_entries(red, rot)]), ()
    k0 = tour.index(nc)  # start node of robot 0
    rot = tour[k0:] + tour[:k0]
    routes: list[tuple[int, ...]] = [()] * m
    finishes = [0] * m
    i = 0
    while i < len(rot):
        r = rot[i] - nc
        if not 0 <= r < m:
            raise WatchmanError("the ATSP tour does not alternate start and finish depots")
        j = i + 1
        while rot[j] < nc:
            j += 1
        routes[r] = _entries(red, rot[i + 1 : j])
        finishes[r] = rot[j] - nc - m
        i = j + 1
    return shortcut_routes(routes), tuple(finishes)


def _entries(red: AtspReduction, seq: list[int]) -> tuple[int, ...]:
    """Vertices of the copies where ``seq`` enters a new cluster (repeats collapsed)."""
    out: list[int] = []
    prev = -1
    for a in seq:
        v, k = red.copies[a]
        if k != prev and (not out or out[-1] != v):
            out.append(v)
        prev = k
    return tuple(out)
