"""GTSP-specific local search for symmetric closed tours with one vertex per cluster.

An iterated local search over the cluster order, seeded by another solver's tour:

* cluster optimisation: for a fixed cyclic cluster order, the best vertex of every cluster
  by a shortest path through the cluster layers, from each vertex of the smallest cluster
  back to itself (exact for that order; ``O(|C_0| Σ |C_i||C_{i+1}|)``);
* 2-opt on the tour (the best of all segment reversals, one vectorised evaluation);
* cluster insertion: take one cluster out and put it back between any two neighbours with
  its best vertex there (every vertex and every gap in one vectorised evaluation);
* at a local optimum of all three, a kick: a few clusters (random ones, or those whose
  vertices lie nearest a random tour vertex) leave and are reinserted greedily, as in the
  removal/insertion moves of Smith and Imeson's GLNS (Comput. Oper. Res. 87, 2017, §3);
  a kicked, re-descended tour within 0.1 % of the best continues the walk (threshold
  acceptance), else the walk continues from the previous tour.

The tour returned is never worse than the seed's: the search only ever replaces the best
tour by a strictly cheaper one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from coordinator.errors import WatchmanError
from coordinator.watchman.gtsp import (
    GtspInstance,
    GtspSolution,
    check_solution,
    route_cost,
)
from coordinator.watchman.gtsp_sym import symmetric_applicable
from coordinator.watchman.solver import GtspSolver

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
_SHARE = 4  # a kick moves at most a quarter of the clusters
_ACCEPT = 1e-3  # a kicked tour within 0.1 % of the best becomes the walk's next start


def _default_rng() -> np.random.Generator:
    return np.random.default_rng(0)


@dataclass(frozen=True, slots=True, kw_only=True)
class GtspLocalSearch:
    """Improve a seed solver's tour by iterated GTSP local search.

    Instances outside the search's scope (depots, several robots, overlapping clusters,
    asymmetric costs, fewer than four clusters) get the seed's solution unchanged.

    Attributes:
        seed: the solver whose tour starts the search.
        time_limit_s: search time after the seed has returned.
        max_stall: kicks without an improvement after which the search stops early.
        rng: source of the kicks.
    """

    seed: GtspSolver
    time_limit_s: float = 1.0
    max_stall: int = 1000
    rng: np.random.Generator = field(default_factory=_default_rng)

    def __post_init__(self) -> None:
        if not self.time_limit_s > 0:
            raise WatchmanError(f"time_limit_s must be > 0, got {self.time_limit_s}")
        if self.max_stall < 0:
            raise WatchmanError(f"max_stall must be >= 0, got {self.max_stall}")

    def solve(self, instance: GtspInstance) -> GtspSolution:
        """The seed's tour, improved until the time limit or ``max_stall`` idle kicks."""
        t0 = time.perf_counter()
        start = self.seed.solve(instance)
        if not symmetric_applicable(instance) or len(instance.clusters) < 4:
            return start
        check_solution(instance, start.routes, start.finishes)
        search = _Search(instance)
        deadline = time.perf_counter() + self.time_limit_s
        tour = search.improve(np.asarray(start.routes[0], dtype=np.int64))
        best, best_cost = tour, search.cost(tour)
        found_at = time.perf_counter() - t0
        current, stall = tour, 0
        while stall < self.max_stall and time.perf_counter() < deadline:
            cand = search.improve(search.kick(current, self.rng))
            cost = search.cost(cand)
            if cost <= best_cost * (1 + _ACCEPT):
                current = cand  # threshold acceptance: walk near the best tour
            if cost < best_cost - 1e-9 * max(1.0, best_cost):
                best, best_cost, stall = cand, cost, 0
                found_at = time.perf_counter() - t0
            else:
                stall += 1
        route = tuple(int(v) for v in best)
        cost = route_cost(instance, [route], ())
        if cost >= start.cost:  # the seed's tour stands; the time is the whole solve's
            return replace(start, solve_time_s=time.perf_counter() - t0)
        return GtspSolution(
            routes=(route,),
            finishes=(),
            cost=cost,
            lower_bound=min(start.lower_bound, cost),
            solve_time_s=time.perf_counter() - t0,
            time_to_best_s=found_at,
            rounding_error_bound=0.0,
            solver=f"{start.solver}+local",
            nodes=instance.n,
        )


class _Search:
    """The neighbourhoods of one instance; tours are vertex arrays, one per cluster."""

    def __init__(self, inst: GtspInstance) -> None:
        self.d = inst.distance.astype(np.float64)
        self.clusters = [np.asarray(c, dtype=np.int64) for c in inst.clusters]
        self.owner = np.full(inst.n, -1, dtype=np.int64)
        for k, c in enumerate(self.clusters):
            self.owner[c] = k
        self.members = np.flatnonzero(self.owner >= 0)  # every vertex of some cluster
        self.k = len(self.clusters)

    def cost(self, tour: IntArray) -> float:
        """Length of the closed tour."""
        return float(self.d[tour, np.roll(tour, -1)].sum())

    def improve(self, tour: IntArray) -> IntArray:
        """Descend with 2-opt, cluster insertion and cluster optimisation to a local optimum."""
        cost = self.cost(tour)
        while True:
            tour = self.two_opt(tour)
            tour = self.insertion(tour)
            tour = self.optimise_vertices(tour)
            new = self.cost(tour)
            if new >= cost - 1e-9 * max(1.0, cost):
                return tour
            cost = new

    def two_opt(self, tour: IntArray) -> IntArray:
        """Apply the best improving segment reversal until none is left."""
        d, k = self.d, tour.size
        iu, ju = np.triu_indices(k, 2)
        ok = ~((iu == 0) & (ju == k - 1))  # those two edges touch: not a move
        iu, ju = iu[ok], ju[ok]
        while True:
            a, b = tour, np.roll(tour, -1)
            old = d[a, b]
            delta = d[a[iu], a[ju]] + d[b[iu], b[ju]] - old[iu] - old[ju]
            m = int(np.argmin(delta))
            if delta[m] >= -1e-9 * max(1.0, float(old.sum())):
                return tour
            i, j = int(iu[m]), int(ju[m])
            tour = np.concatenate([tour[: i + 1], tour[i + 1 : j + 1][::-1], tour[j + 1 :]])

    def insertion(self, tour: IntArray) -> IntArray:
        """Move one cluster (with a fresh vertex) to its best gap until no move improves."""
        d, k = self.d, tour.size
        w = self.members
        while True:
            prev, nxt = np.roll(tour, 1), np.roll(tour, -1)
            pos = np.empty(self.k, dtype=np.int64)
            pos[self.owner[tour]] = np.arange(k)
            # Saving from taking out the cluster at each position.
            gain = d[prev, tour] + d[tour, nxt] - d[prev, nxt]
            # Cost of inserting vertex w into the gap after position q.
            ins = d[tour[None, :], w[:, None]] + d[w[:, None], nxt[None, :]] - d[tour, nxt]
            p = pos[self.owner[w]]
            ins[np.arange(w.size), p] = np.inf  # gaps next to the removed cluster
            ins[np.arange(w.size), (p - 1) % k] = np.inf
            delta = ins - gain[p][:, None]
            r, q = np.unravel_index(int(np.argmin(delta)), delta.shape)
            if delta[r, q] >= -1e-9 * max(1.0, float(gain.sum())):
                return tour
            pr = int(p[r])
            rest = np.delete(tour, pr)
            at = int(q) if q < pr else int(q) - 1  # gap index after the removal
            tour = np.insert(rest, at + 1, w[r])

    def optimise_vertices(self, tour: IntArray) -> IntArray:
        """The best vertex per cluster for the tour's cyclic cluster order (layered DP)."""
        order = self.owner[tour]
        sizes = np.array([self.clusters[c].size for c in order])
        order = np.roll(order, -int(np.argmin(sizes)))
        layers = [self.clusters[c] for c in order]
        d = self.d
        first = layers[0]
        dist = d[np.ix_(first, layers[1])]  # (starts, vertices of layer 1)
        back: list[IntArray] = []
        for i in range(2, len(layers)):
            step = dist[:, :, None] + d[np.ix_(layers[i - 1], layers[i])][None, :, :]
            arg = np.argmin(step, axis=1)
            back.append(arg)
            dist = np.take_along_axis(step, arg[:, None, :], axis=1)[:, 0, :]
        close = dist + d[np.ix_(layers[-1], first)].T
        s, j = np.unravel_index(int(np.argmin(close)), close.shape)
        picks = [int(j)]
        for arg in reversed(back):
            picks.append(int(arg[s, picks[-1]]))
        picks.append(int(s))
        idx = picks[::-1]  # index in layer 0, 1, ..., K-1
        return np.array([layers[i][idx[i]] for i in range(len(layers))], dtype=np.int64)

    def kick(self, tour: IntArray, rng: np.random.Generator) -> IntArray:
        """Remove a few random clusters and reinsert each at its cheapest gap and vertex.

        Between 2 and ``max(2, K / _SHARE)`` clusters leave, chosen uniformly or as the
        tour vertices nearest to a random one; they return one at a time, in that order,
        each where it adds the least length (a large-neighbourhood step).
        """
        k = tour.size
        top = max(2, min(k - 3, k // _SHARE))
        r = int(rng.integers(2, top + 1))
        if rng.random() < 0.5:
            out = rng.choice(k, r, replace=False)
        else:  # a random vertex of the tour and its nearest tour vertices
            centre = tour[int(rng.integers(k))]
            out = np.argsort(self.d[centre, tour])[:r]
        rest = np.delete(tour, out)
        d = self.d
        for c in self.owner[tour[out]].tolist():
            w = self.clusters[c]
            nxt = np.roll(rest, -1)
            ins = d[rest[None, :], w[:, None]] + d[w[:, None], nxt[None, :]] - d[rest, nxt]
            i, q = np.unravel_index(int(np.argmin(ins)), ins.shape)
            rest = np.insert(rest, int(q) + 1, w[i])
        return rest
