"""The BOTTLENECK max-min LP optimum (reference for the local algorithm), with HiGHS.

max w s.t. sum_{p in P_r} a_{r,p} x_p <= 1 per robot, sum_{p in N(t)} c_{t,p} x_p >= w per
target seen by at least one primitive (an unseen target would pin w to 0 for every
algorithm, so it is left out), x >= 0.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import highspy
import numpy as np

from coordinator.tracking.errors import TrackingError
from coordinator.tracking.model import TrackingProblem
from coordinator.tracking.solver import SolverOptions, TrackingSolution, solution_of

__all__ = ["BottleneckSolution", "LpSolver", "lp_solver", "solve_bottleneck"]


@dataclass(frozen=True, slots=True, kw_only=True)
class BottleneckSolution:
    """Optimal fractional x per primitive and the optimal w."""

    x: dict[int, float]
    omega: float


def solve_bottleneck(problem: TrackingProblem) -> BottleneckSolution:
    """Solve the max-min LP exactly (simplex)."""
    pids = [p.primitive_id for r in problem.robots for p in r.primitives]
    col = {p: k for k, p in enumerate(pids)}
    n = len(pids) + 1  # last column is w
    starts, index, value, lower, upper = [0], [], [], [], []
    for r in problem.robots:
        for p in r.primitives:
            index.append(col[p.primitive_id])
            value.append(p.robot_weight)
        starts.append(len(index))
        lower.append(-highspy.kHighsInf)
        upper.append(1.0)
    cover: dict[int, list[tuple[int, float]]] = {}
    for r in problem.robots:
        for p in r.primitives:
            for t, c in p.sensing:
                cover.setdefault(t, []).append((col[p.primitive_id], c))
    if not cover:  # nothing is seen: w has no covering row and every x is optimal
        return BottleneckSolution(x=dict.fromkeys(pids, 0.0), omega=0.0)
    for _, edges in sorted(cover.items()):
        for k, c in edges:
            index.append(k)
            value.append(c)
        index.append(n - 1)
        value.append(-1.0)
        starts.append(len(index))
        lower.append(0.0)
        upper.append(highspy.kHighsInf)
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = n, len(upper)
    cost = np.zeros(n)
    cost[-1] = 1.0
    lp.col_cost_ = cost
    lp.col_lower_ = np.zeros(n)
    lp.col_upper_ = np.full(n, highspy.kHighsInf)
    lp.row_lower_, lp.row_upper_ = np.array(lower), np.array(upper)
    lp.sense_ = highspy.ObjSense.kMaximize
    lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
    lp.a_matrix_.start_ = np.array(starts, dtype=np.int32)
    lp.a_matrix_.index_ = np.array(index, dtype=np.int32)
    lp.a_matrix_.value_ = np.array(value)
    lp.a_matrix_.num_col_, lp.a_matrix_.num_row_ = n, len(upper)
    h = highspy.Highs()  # type: ignore[no-untyped-call]  # highspy's constructor is untyped
    h.setOptionValue("output_flag", False)
    h.passModel(lp)
    h.run()
    if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        raise TrackingError("BOTTLENECK LP did not solve to optimality")
    xv = h.getSolution().col_value
    return BottleneckSolution(x={p: max(0.0, float(xv[col[p]])) for p in pids}, omega=float(xv[-1]))


def _round(problem: TrackingProblem, x: dict[int, float]) -> dict[int, int]:
    """Each robot takes its primitive of largest x (ties: the smallest primitive id)."""
    return {
        r.robot_id: min(
            r.primitives, key=lambda p: (-x[p.primitive_id], p.primitive_id)
        ).primitive_id
        for r in problem.robots
    }


@dataclass(frozen=True, slots=True, kw_only=True)
class LpSolver:
    """BOTTLENECK LP optimum rounded to the largest x per robot (``"lp"``, a reference)."""

    def solve(self, problem: TrackingProblem) -> TrackingSolution:
        """Solve the LP and round."""
        t0 = time.perf_counter()
        sol = solve_bottleneck(problem)
        return solution_of(problem, _round(problem, sol.x), t0, fractional=sol.x)


def lp_solver(options: SolverOptions) -> LpSolver:
    """The registry's factory (the LP has no options)."""
    del options
    return LpSolver()
