"""Exhaustive oracles for tiny instances: the GTSP by enumeration, the ATSP by Held–Karp.

These are the independent checks of the optimisers: :func:`brute_force_gtsp` enumerates
every covering vertex subset, every order and every split among the robots (and every
matching of finish depots for free pairing); :func:`held_karp_atsp` solves an asymmetric
TSP exactly by dynamic programming over subsets. :class:`BruteForceSolver` is the GTSP
oracle as a member of the solver family (registry name ``"brute-force"``).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from coordinator.errors import WatchmanError
from coordinator.watchman.gtsp import GtspInstance, GtspSolution, Pairing, route_cost

MAX_BRUTE_VERTICES = 7
MAX_HELD_KARP_NODES = 16


def _splits(seq: tuple[int, ...], m: int) -> list[list[tuple[int, ...]]]:
    out = []
    for cuts in itertools.combinations_with_replacement(range(len(seq) + 1), m - 1):
        bounds = (0, *cuts, len(seq))
        out.append([seq[bounds[k] : bounds[k + 1]] for k in range(m)])
    return out


def brute_force_gtsp(instance: GtspInstance) -> GtspSolution:
    """The optimum of a tiny GTSP by enumerating every feasible solution."""
    n, m = instance.n, instance.m
    if n > MAX_BRUTE_VERTICES:
        raise WatchmanError(f"brute force handles at most {MAX_BRUTE_VERTICES} vertices, got {n}")
    t0 = time.perf_counter()
    finish_orders: list[tuple[int, ...]]
    if instance.closed:
        finish_orders = [()]
    elif instance.pairing is Pairing.FIXED:
        finish_orders = [tuple(range(m))]
    else:
        finish_orders = list(itertools.permutations(range(m)))
    best = math.inf
    best_routes: list[tuple[int, ...]] = []
    best_finish: tuple[int, ...] = ()
    for size in range(1, n + 1):
        for subset in itertools.combinations(range(n), size):
            chosen = set(subset)
            hits = [len(chosen.intersection(c)) for c in instance.clusters]
            if min(hits) == 0 or (instance.exactly_one and max(hits) > 1):
                continue
            for order in itertools.permutations(subset):
                if instance.closed:
                    if order[0] != subset[0]:
                        continue  # a cycle: fix its first vertex
                    cost = route_cost(instance, [order], ())
                    if cost < best:
                        best, best_routes, best_finish = cost, [order], ()
                    continue
                for routes in _splits(order, m):
                    for fin in finish_orders:
                        cost = route_cost(instance, routes, fin)
                        if cost < best:
                            best, best_routes, best_finish = cost, routes, fin
    if not math.isfinite(best):
        raise WatchmanError("no feasible solution exists")
    return GtspSolution(
        routes=tuple(best_routes),
        finishes=best_finish,
        cost=best,
        lower_bound=best,
        proven_optimal=True,
        solve_time_s=time.perf_counter() - t0,
        solver="brute-force",
        nodes=n,
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class BruteForceSolver:
    """The enumeration oracle behind the solver Protocol (at most 7 vertices)."""

    def solve(self, instance: GtspInstance) -> GtspSolution:
        """The proven optimum by enumeration; :class:`WatchmanError` above 7 vertices."""
        return brute_force_gtsp(instance)


def brute_force_solver(time_limit_s: float, size_hint: int) -> BruteForceSolver:
    """The registry's ``"brute-force"`` (enumeration needs no time limit or size hint)."""
    return BruteForceSolver()


def held_karp_atsp(cost: NDArray[np.int64]) -> tuple[int, list[int]]:
    """Optimal Hamiltonian cycle of an asymmetric cost matrix (Held–Karp DP).

    Returns the cycle cost and the node order starting at node 0.
    """
    n = cost.shape[0]
    if n > MAX_HELD_KARP_NODES:
        raise WatchmanError(f"Held–Karp handles at most {MAX_HELD_KARP_NODES} nodes, got {n}")
    if n == 1:
        return int(cost[0, 0]), [0]
    big = np.iinfo(np.int64).max // 4
    full = 1 << (n - 1)  # subsets of nodes 1..n-1
    dp = np.full((full, n), big, dtype=np.int64)
    parent = np.full((full, n), -1, dtype=np.int64)
    for j in range(1, n):
        dp[1 << (j - 1), j] = cost[0, j]
        parent[1 << (j - 1), j] = 0
    for mask in range(1, full):
        for j in range(1, n):
            bit = 1 << (j - 1)
            if not mask & bit or mask == bit:
                continue
            prev = mask ^ bit
            cand = dp[prev] + cost[:, j]
            cand[0] = big
            k = int(np.argmin(cand))
            if cand[k] < dp[mask, j]:
                dp[mask, j] = cand[k]
                parent[mask, j] = k
    last = dp[full - 1] + cost[:, 0]
    last[0] = big
    j = int(np.argmin(last))
    total = int(last[j])
    order = []
    mask = full - 1
    while j > 0:
        order.append(j)
        k = int(parent[mask, j])
        mask ^= 1 << (j - 1)
        j = k
    return total, [0, *order[::-1]]
