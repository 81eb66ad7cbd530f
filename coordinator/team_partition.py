"""Graph partitioning for team formation: the :class:`Partitioner` extension point and METIS.

:class:`MetisPartitioner` runs pymetis (METIS recursive bisection, seeded) and then a local
search that only ever lowers the cut: single-vertex moves, and merging two parts while
cutting off one vertex. docs/teams.md has why and the measured gap to the optimum.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt
import pymetis

from coordinator.team_graph import IntArray, TeamError

__all__ = ["MetisPartitioner", "Partitioner", "cut_weight"]


class Partitioner(Protocol):
    """Splits a weighted graph into exactly ``k`` non-empty parts with a small cut."""

    def partition(self, weights: IntArray, k: int) -> IntArray:
        """Part index in ``0..k-1`` per vertex; every part non-empty.

        Args:
            weights: ``(n, n)`` symmetric non-negative integer weights, zero diagonal.
            k: ``1 <= k <= n``.
        """
        ...


def cut_weight(weights: npt.NDArray[Any], labels: npt.ArrayLike) -> float:
    """Total weight of the edges whose ends lie in different parts (each edge once)."""
    lab = np.asarray(labels)
    return float(np.where(lab[:, None] != lab[None, :], weights, 0).sum() / 2)


@dataclass(frozen=True, slots=True, kw_only=True)
class MetisPartitioner:
    """pymetis k-way partitioning, seeded, then a cut-lowering local search.

    METIS balances part sizes; teams need not be balanced (three UGVs in one wing and twelve
    in another are two teams), and METIS's own refinement keeps its balance. So METIS is run
    twice: at its default imbalance tolerance (``ufactor`` 30) and at the one that admits a
    part of ``n - k + 1`` UGVs next to ``k - 1`` of one; recursive bisection (its k-way
    scheme left parts empty on most graphs of n <= 7 tried), ``ncuts`` tries per
    run. Each result has any empty part filled by the vertex cheapest to cut off, then a
    local search moves single vertices, or merges two parts and cuts off one vertex, while
    the cut drops. The lower cut wins; ties go to the balanced run. Deterministic for one
    seed. Measured against brute force on tiny graphs: docs/teams.md.

    Attributes:
        seed: METIS ``seed`` option.
        ncuts: METIS ``ncuts`` option (partitionings tried per call, best kept).
    """

    seed: int = 0
    ncuts: int = 3

    def partition(self, weights: IntArray, k: int) -> IntArray:
        """See :class:`Partitioner`."""
        n = len(weights)
        if not 1 <= k <= n:
            raise TeamError(f"k must be between 1 and the number of vertices {n}, got {k}")
        if k == 1:
            return np.zeros(n, dtype=np.int64)
        if k == n:
            return np.arange(n, dtype=np.int64)
        adjacency, eweights = _csr(weights)
        best: tuple[float, IntArray] | None = None
        for ufactor in _ufactor_ladder(n, k):
            options = pymetis.Options(seed=self.seed, ufactor=ufactor, ncuts=self.ncuts)
            result = pymetis.part_graph(
                k, adjacency, eweights=eweights, options=options, recursive=True
            )
            labels = np.asarray(result.vertex_part, dtype=np.int64)
            complete = len(np.unique(labels)) == k
            labels = _local_search(weights, _fill_empty(weights, labels, k), k)
            cut = cut_weight(weights, labels)
            if best is None or cut < best[0]:
                best = (cut, labels)
            if not complete:
                # Looser tolerances only leave more parts empty (and METIS then prints
                # "Cannot bisect a graph with 0 vertices" on stdout): stop climbing.
                break
        if best is None:  # the ladder is never empty; kept for the type checker
            raise TeamError("no partition computed")
        return best[1]


def _csr(weights: IntArray) -> tuple[pymetis.CSRAdjacency, list[int]]:
    """The graph in METIS's CSR form: both directions of every edge of weight > 0."""
    rows, cols = np.nonzero(weights)
    starts = np.searchsorted(rows, np.arange(len(weights) + 1))
    adjacency = pymetis.CSRAdjacency(adj_starts=starts.tolist(), adjacent=cols.tolist())
    return adjacency, weights[rows, cols].tolist()


def _ufactor_ladder(n: int, k: int) -> list[int]:
    # METIS allows parts up to (1 + ufactor/1000) * n / k vertices; `widest` admits n - k + 1.
    # Two rungs: METIS's k-way default (balanced) and the widest. Intermediate rungs (30, 90,
    # 270, ...) found no better cut on 3000 brute-forced graphs and doubled the time.
    widest = max(1, math.ceil(1000 * (k * (n - k + 1) / n - 1)))
    return [30, widest] if widest > 30 else [widest]


def _connections(weights: IntArray, labels: IntArray, k: int) -> IntArray:
    """``[v, p]`` total weight from vertex ``v`` to part ``p``."""
    onehot = np.zeros((len(labels), k), dtype=np.int64)
    onehot[np.arange(len(labels)), labels] = 1
    conn: IntArray = weights @ onehot
    return conn


def _fill_empty(weights: IntArray, labels: IntArray, k: int) -> IntArray:
    """Give each empty part the vertex whose move there costs least (from a part of >= 2)."""
    labels = labels.copy()
    for part in range(k):
        sizes = np.bincount(labels, minlength=k)
        if sizes[part]:
            continue
        own = _connections(weights, labels, k)[np.arange(len(labels)), labels]
        cost = np.where(sizes[labels] >= 2, own, np.iinfo(np.int64).max)
        labels[int(np.argmin(cost))] = part
    return labels


def _local_search(weights: IntArray, labels: IntArray, k: int) -> IntArray:
    """Lower the cut until no move helps; parts stay non-empty. Each move lowers the integer
    cut, so the search ends.

    Moves: a vertex of a part of >= 2 goes to another part; or two parts merge and the vertex
    cheapest to cut off (from a part that keeps another member) becomes the freed part. The
    second move is what single moves cannot do: turn {a}, {b} into {a, b} while cutting off
    a lone outlier elsewhere.
    """
    labels = labels.copy()
    n = len(labels)
    rows = np.arange(n)
    while True:
        conn = _connections(weights, labels, k)
        sizes = np.bincount(labels, minlength=k)
        own = conn[rows, labels]
        gain = conn - own[:, None]
        gain[rows, labels] = 0
        gain[sizes[labels] < 2, :] = 0
        v, p = np.unravel_index(int(np.argmax(gain)), gain.shape)
        # A move is (vertex, to part, -1) or (part a, part b, vertex cut off into b).
        best_gain, move, merge = int(gain[v, p]), (int(v), int(p), -1), False
        merge_gain, pair, cut_off = _best_merge(labels, conn, k)
        if merge_gain > best_gain:
            best_gain, move, merge = merge_gain, (pair[0], pair[1], cut_off), True
        if best_gain <= 0:
            return labels
        if merge:
            a, b, cut_off = move
            labels[labels == b] = a
            labels[cut_off] = b
        else:
            vertex, to_part, _ = move
            labels[vertex] = to_part


def _best_merge(labels: IntArray, conn: IntArray, k: int) -> tuple[int, tuple[int, int], int]:
    """The best "merge parts a < b, cut off vertex u into b" move: (gain, (a, b), u).

    Merging gains the weight between a and b; cutting off u costs its weight to the rest of
    its part after the merge: ``conn[u, a] + conn[u, b]`` for u inside the merged part, its
    own part's weight for u outside (only from a part of >= 2). Gain 0: no move helps.
    """
    n = len(labels)
    never = np.iinfo(np.int64).max
    sizes = np.bincount(labels, minlength=k)
    own = conn[np.arange(n), labels]
    between = np.zeros((k, k), dtype=np.int64)
    np.add.at(between, labels, conn)
    # Per part, the least of a per-vertex cost and the lowest vertex that has it (argmin's
    # first minimum): vertices sorted by part, then by index; every part is non-empty.
    order = np.lexsort((np.arange(n), labels))
    starts = np.searchsorted(labels[order], np.arange(k))
    # Inside: for u in part x merged with part y the cost is own[u] + conn[u, y].
    inside, inside_who = _part_minima(own[:, None] + conn, order, starts, labels)
    # Outside: the cheapest vertex of each part of >= 2, and the best part that is not a, b.
    cheap = np.where(sizes[labels] >= 2, own, never)
    least, least_who = _part_minima(cheap[:, None], order, starts, labels)
    cheapest, cheapest_who = least[:, 0], least_who[:, 0]
    ranked = np.argsort(cheapest, kind="stable")[: min(3, k)]
    a_idx, b_idx = _pairs(k)
    best_cost = np.full(len(a_idx), never, dtype=np.int64)
    best_who = np.full(len(a_idx), -1, dtype=np.int64)
    for c in ranked[::-1]:  # the best-ranked part not in the pair wins: assigned last
        ok = (a_idx != c) & (b_idx != c) & (cheapest[c] != never)
        best_cost[ok], best_who[ok] = cheapest[c], cheapest_who[c]
    for x, y in ((a_idx, b_idx), (b_idx, a_idx)):
        better = inside[x, y] < best_cost
        best_cost[better], best_who[better] = inside[x, y][better], inside_who[x, y][better]
    gains = np.where(
        best_cost == never, 0, between[a_idx, b_idx] - np.minimum(best_cost, never // 2)
    )
    if not len(gains) or gains.max() <= 0:
        return 0, (-1, -1), -1
    i = int(np.argmax(gains))
    return int(gains[i]), (int(a_idx[i]), int(b_idx[i])), int(best_who[i])


@functools.lru_cache(maxsize=64)
def _pairs(k: int) -> tuple[IntArray, IntArray]:
    """The part pairs ``a < b`` of ``k`` parts (read-only: shared between calls)."""
    a, b = np.triu_indices(k, k=1)
    a.flags.writeable = b.flags.writeable = False
    return a, b


def _part_minima(
    cost: IntArray, order: IntArray, starts: IntArray, labels: IntArray
) -> tuple[IntArray, IntArray]:
    """``(k, m)`` least ``cost[u, c]`` over the vertices ``u`` of each part, and the lowest
    such ``u``: ``order`` sorts the vertices by part then index, ``starts`` is where each
    part begins in it."""
    ranked = cost[order]
    least = np.minimum.reduceat(ranked, starts, axis=0)
    first = np.where(ranked == least[labels[order]], np.arange(len(order))[:, None], len(order))
    who: IntArray = order[np.minimum.reduceat(first, starts, axis=0)]
    return least, who
