"""The HiGHS model of the general GTSP MILP: arc indexing, rows, cuts and separation.

The formulation is described in :mod:`coordinator.watchman.milp` (which drives the rounds);
this module builds it (binary arc variables ``x``, visit variables ``y``, robot labels
``z`` for fixed pairing), runs the root cutting-plane loop on the LP relaxation and
separates subtours from integer solutions.
"""

from __future__ import annotations

import itertools
import math
import time

import highspy
import numpy as np

from coordinator.watchman.gtsp import GtspInstance, GtspSolution, Pairing
from coordinator.watchman.separation import fractional_cuts

__all__ = ["MilpModel", "Row"]

#: One constraint row: column indices, coefficients, lower and upper bound.
Row = tuple[list[int], list[float], float, float]


class MilpModel:
    """The HiGHS model with its arc indexing and separation routine."""

    def __init__(self, inst: GtspInstance, strengthen: bool) -> None:
        self.inst, self.strengthen = inst, strengthen
        n, m = inst.n, inst.m
        self.n, self.m = n, m
        self.arcs: list[tuple[int, int]] = []
        costs: list[float] = []
        for u in range(n):
            for v in range(n):
                if u != v:
                    self.arcs.append((u, v))
                    costs.append(float(inst.distance[u, v]))
        depots = inst.depots
        if depots is not None:
            for r in range(m):
                for v in range(n):
                    self.arcs.append((n + r, v))
                    costs.append(float(depots.start[r, v]))
            for v in range(n):
                for q in range(m):
                    self.arcs.append((v, n + m + q))
                    costs.append(float(depots.finish[v, q]))
            for r in range(m):
                for q in range(m):
                    if inst.pairing is Pairing.FREE or q == r:
                        self.arcs.append((n + r, n + m + q))
                        costs.append(float(depots.direct[r, q]))
        self.n_arcs = len(self.arcs)
        self.y0 = self.n_arcs
        self.labels = not inst.closed and inst.pairing is Pairing.FIXED and m > 1
        self.z0 = self.y0 + n
        n_cols = self.z0 + (n * m if self.labels else 0)
        self.n_cols = n_cols
        h = highspy.Highs()  # type: ignore[no-untyped-call]  # highspy ships no stubs
        h.setOptionValue("output_flag", False)
        h.addVars(n_cols, np.zeros(n_cols), np.ones(n_cols))
        obj = np.zeros(n_cols)
        obj[: self.n_arcs] = costs
        h.changeColsCost(n_cols, np.arange(n_cols, dtype=np.int32), obj)
        n_int = self.z0
        h.changeColsIntegrality(
            n_int,
            np.arange(n_int, dtype=np.int32),
            np.full(n_int, highspy.HighsVarType.kInteger),
        )
        self.h = h
        self.out_arcs: list[list[int]] = [[] for _ in range(n + 2 * m)]
        self.in_arcs: list[list[int]] = [[] for _ in range(n + 2 * m)]
        for a, (u, v) in enumerate(self.arcs):
            self.out_arcs[u].append(a)
            self.in_arcs[v].append(a)
        self.add_rows(self._base_rows())

    def _base_rows(self) -> list[Row]:
        inst, n, m = self.inst, self.n, self.m
        rows: list[Row] = []
        for v in range(n):
            for arcs in (self.in_arcs[v], self.out_arcs[v]):
                rows.append(([*arcs, self.y0 + v], [1.0] * len(arcs) + [-1.0], 0.0, 0.0))
        if not inst.closed:
            for r in range(m):
                arcs = self.out_arcs[n + r]
                rows.append((arcs, [1.0] * len(arcs), 1.0, 1.0))
                arcs = self.in_arcs[n + m + r]
                rows.append((arcs, [1.0] * len(arcs), 1.0, 1.0))
        hi = 1.0 if inst.exactly_one else math.inf
        for c in inst.clusters:
            rows.append(([self.y0 + v for v in c], [1.0] * len(c), 1.0, hi))
            if self.strengthen and self._entry_cut_valid(set(c)):
                rows.append(self._entry_row(set(c), None))
        if not inst.closed or (inst.exactly_one and len(inst.clusters) >= 3):
            index = {arc: a for a, arc in enumerate(self.arcs)}
            for u in range(n):
                for v in range(u + 1, n):
                    ab = [index[(u, v)], index[(v, u)]]
                    rows.append(([*ab, self.y0 + u], [1.0, 1.0, -1.0], -math.inf, 0.0))
        if self.labels:
            rows.extend(self._label_rows())
        return rows

    def _label_rows(self) -> list[Row]:
        """Robot labels z[v, r] propagate along arcs so robot r ends at finish r."""
        n, m = self.n, self.m
        rows: list[Row] = []
        z = self.z0
        for v in range(n):
            cols = [z + v * m + r for r in range(m)]
            rows.append(([*cols, self.y0 + v], [1.0] * m + [-1.0], 0.0, 0.0))
        for a, (u, v) in enumerate(self.arcs):
            if u < n and v < n:
                for r in range(m):
                    rows.append(
                        ([z + v * m + r, z + u * m + r, a], [1.0, -1.0, -1.0], -1.0, math.inf)
                    )
            elif u >= n + m or v >= n + m:
                if u < n:
                    q = v - n - m
                    rows.append(([z + u * m + q, a], [1.0, -1.0], 0.0, math.inf))
            elif v < n:
                r = u - n
                rows.append(([z + v * m + r, a], [1.0, -1.0], 0.0, math.inf))
        return rows

    def root_cuts(self, deadline: float) -> float:
        """Cutting-plane loop on the LP relaxation with min-cut separation.

        Returns the best LP bound reached (a valid lower bound on the optimum; 0 if none).
        """
        h, n_int = self.h, self.z0
        bound = 0.0
        cols = np.arange(n_int, dtype=np.int32)
        h.changeColsIntegrality(n_int, cols, np.full(n_int, highspy.HighsVarType.kContinuous))
        while time.perf_counter() < deadline:
            # HiGHS's time_limit is on the Highs object's cumulative run time, not per run.
            left = max(1e-3, deadline - time.perf_counter())
            h.setOptionValue("time_limit", float(h.getRunTime()) + left)
            h.run()
            if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
                break
            bound = max(bound, float(h.getInfo().objective_function_value))
            val = np.asarray(h.getSolution().col_value)
            found = fractional_cuts(
                self.arcs,
                val[: self.n_arcs],
                val[self.y0 : self.y0 + self.n],
                self.n,
                self.m,
                self.inst.clusters,
                self.inst.closed,
            )
            if not found:
                break
            self.add_rows([self._entry_row(set(s), v) for s, v in found])
        h.changeColsIntegrality(n_int, cols, np.full(n_int, highspy.HighsVarType.kInteger))
        return bound

    def _entry_cut_valid(self, s: set[int]) -> bool:
        if not self.inst.closed:
            return True
        # A closed tour must enter S only if some cluster lies wholly outside S.
        return any(s.isdisjoint(c) for c in self.inst.clusters)

    def _entry_row(self, s: set[int], v: int | None) -> Row:
        """``x(δ⁻(S)) >= 1`` or, with a vertex ``v``, ``x(δ⁻(S)) >= y_v``."""
        arcs = [a for w in s for a in self.in_arcs[w] if self.arcs[a][0] not in s]
        if v is None:
            return (arcs, [1.0] * len(arcs), 1.0, math.inf)
        return ([*arcs, self.y0 + v], [1.0] * len(arcs) + [-1.0], 0.0, math.inf)

    def add_rows(self, rows: list[Row]) -> None:
        """Append constraint rows to the model."""
        if not rows:
            return
        starts: list[int] = []
        idx: list[int] = []
        val: list[float] = []
        for cols, coefs, _, _ in rows:
            starts.append(len(idx))
            idx.extend(cols)
            val.extend(coefs)
        self.h.addRows(
            len(rows),
            np.array([r[2] for r in rows]),
            np.array([r[3] for r in rows]),
            len(idx),
            np.array(starts, dtype=np.int32),
            np.array(idx, dtype=np.int32),
            np.array(val, dtype=np.float64),
        )

    def _seed(self, sol: GtspSolution) -> None:
        col = np.zeros(self.n_cols)
        index = {arc: a for a, arc in enumerate(self.arcs)}
        n, m = self.n, self.m
        for r, route in enumerate(sol.routes):
            if self.inst.closed:
                seq = [*route, route[0]]
            else:
                seq = [n + r, *route, n + m + sol.finishes[r]]
            for u, v in itertools.pairwise(seq):
                if u != v:
                    col[index[(u, v)]] = 1.0
            for v in route:
                col[self.y0 + v] = 1.0
                if self.labels:
                    col[self.z0 + v * m + r] = 1.0
        self.h.setSolution(self.n_cols, np.arange(self.n_cols, dtype=np.int32), col)

    def run(
        self, time_limit_s: float, gap: float, incumbent: GtspSolution | None
    ) -> tuple[bool, float, tuple[tuple[int, ...], ...], tuple[int, ...], list[Row]] | None:
        """One MILP round: (finished, bound, routes, finishes, subtour cuts) or None."""
        h = self.h
        # Cumulative run time of this Highs object (see root_cuts), plus this round's share.
        h.setOptionValue("time_limit", float(h.getRunTime()) + float(time_limit_s))
        h.setOptionValue("mip_rel_gap", float(gap))
        if incumbent is not None:
            self._seed(incumbent)
        h.run()
        status = h.getModelStatus()
        if status == highspy.HighsModelStatus.kInfeasible:
            return None
        finished = status == highspy.HighsModelStatus.kOptimal
        info = h.getInfo()
        bound = float(info.mip_dual_bound) if math.isfinite(info.mip_dual_bound) else 0.0
        if info.primal_solution_status != 2:  # no feasible point of this round
            return finished, bound, (), (), []
        x = np.asarray(h.getSolution().col_value[: self.n_arcs]) > 0.5
        return (finished, bound, *self._separate(x))

    def _separate(
        self, x: np.ndarray[tuple[int], np.dtype[np.bool_]]
    ) -> tuple[tuple[tuple[int, ...], ...], tuple[int, ...], list[Row]]:
        n, m = self.n, self.m
        succ: dict[int, int] = {}
        for a in np.flatnonzero(x):
            u, v = self.arcs[int(a)]
            succ[u] = v
        on_route: set[int] = set()
        routes: list[tuple[int, ...]] = []
        finishes: list[int] = []
        if not self.inst.closed:
            for r in range(m):
                seq, u = [], succ[n + r]
                while u < n:
                    seq.append(u)
                    u = succ[u]
                routes.append(tuple(seq))
                finishes.append(u - n - m)
                on_route.update(seq)
        cycles: list[list[int]] = []
        left = {u for u in succ if u < n and u not in on_route}
        while left:
            cyc, u = [], min(left)
            while u in left:
                left.discard(u)
                cyc.append(u)
                u = succ[u]
            cycles.append(cyc)
        if self.inst.closed and len(cycles) == 1:
            return (tuple(cycles[0]),), (), []
        if not cycles:
            return tuple(routes), tuple(finishes), []
        cuts: list[Row] = []
        if not self.inst.closed:
            # Clusters served by no route lie wholly outside the routes: enter them.
            t = set(range(n)) - on_route
            if any(t.issuperset(c) for c in self.inst.clusters):
                cuts.append(self._entry_row(t, None))
        for cyc in cycles:
            # The clusters this subtour serves, taken whole, must be entered from outside.
            s = {v for c in self.inst.clusters if not set(c).isdisjoint(cyc) for v in c}
            if self._entry_cut_valid(s) and self._violated(self._entry_row(s, None), x):
                cuts.append(self._entry_row(s, None))
            elif not self.inst.closed:
                cuts.extend(self._entry_row(set(cyc), v) for v in cyc)
            else:
                cuts.extend(self._closed_cuts(cyc, cycles))
        return tuple(routes), tuple(finishes), cuts

    def _violated(self, row: Row, x: np.ndarray[tuple[int], np.dtype[np.bool_]]) -> bool:
        cols, coefs, lo, _ = row
        lhs = sum(c for col, c in zip(cols, coefs, strict=True) if col < self.n_arcs and x[col])
        return lhs < lo - 0.5

    def _closed_cuts(self, cyc: list[int], cycles: list[list[int]]) -> list[Row]:
        """``x(δ⁻(S)) >= y_u + y_w - 1`` for ``u`` in the subtour ``S``, ``w`` outside."""
        s = set(cyc)
        other = next(c[0] for c in cycles if c is not cyc)
        arcs = [a for w in s for a in self.in_arcs[w] if self.arcs[a][0] not in s]
        return [
            (
                [*arcs, self.y0 + u, self.y0 + other],
                [1.0] * len(arcs) + [-1.0, -1.0],
                -1.0,
                math.inf,
            )
            for u in cyc
        ]
