"""WINNERTAKESALL (thesis Eq. 3.1-3.2) solved exactly as a linearised MILP.

Eq. 3.2 maximises sum_j sum_i y_i^j (sum_m c_{i,m}^j x_m^i) subject to Eq. 3.1
(sum_m x_m^i <= 1 per robot, sum_i y_i^j <= 1 per target), x, y binary. The products
y_i^j x_m^i are replaced by w_{m,j} in [0, 1] for every sensing edge (primitive m of robot i
senses target j, c > 0) with w <= x_m^i and w <= y_i^j. Because c > 0 and the problem
maximises, w = min(x, y) = x*y at an optimum, so the linearisation is exact without the
w >= x + y - 1 row. y_i^j exists only for robot/target pairs joined by some edge.

The cvxpy model (``build_cvxpy``) is the source of truth; ``solve_highs`` builds an
equivalent, tighter matrix directly for HiGHS (no cvxpy model-building overhead), tested
against it. Two changes, neither altering the optimum: (a) the per-edge rows w <= y are
summed per robot/target pair, sum_{m in P^i} w_{m,j} <= y_i^j, which is valid because a
binary x picks at most one m of robot i (Eq. 3.1), and tighter in the LP relaxation;
(b) y is continuous in [0, 1]: for binary x each target's value is then
sum_i y_i^j c_{i,m_i}^j with sum_i y_i^j <= 1, whose maximum over y is attained at a
vertex (y binary), so it equals Eq. 3.2 exactly. Only the x columns branch.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cvxpy as cp
import highspy
import numpy as np
import numpy.typing as npt

from coordinator.tracking.errors import TrackingError
from coordinator.tracking.model import TrackingProblem
from coordinator.tracking.solver import SolverOptions, TrackingSolution, solution_of

__all__ = [
    "MilpResult",
    "OptimalSolver",
    "WtaIndex",
    "build_cvxpy",
    "optimal_solver",
    "solve_cvxpy",
    "solve_highs",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class WtaIndex:
    """Column layout of the linearised program: x, then y, then w."""

    prim_ids: tuple[int, ...]
    robot_rows: tuple[tuple[int, ...], ...]  # x columns of each robot (Eq. 3.1 first row)
    pairs: tuple[tuple[int, int], ...]  # (robot id, target id) with a y column
    edges: tuple[tuple[int, int, int, float], ...]  # (x col, y col, target, c) per w column

    @property
    def n_cols(self) -> int:
        """Total number of columns."""
        return len(self.prim_ids) + len(self.pairs) + len(self.edges)

    @staticmethod
    def of(problem: TrackingProblem) -> WtaIndex:
        """Lay out the columns for ``problem`` in id order."""
        prim_ids: list[int] = []
        rows: list[tuple[int, ...]] = []
        pair_col: dict[tuple[int, int], int] = {}
        raw: list[tuple[int, tuple[int, int], int, float]] = []
        for r in problem.robots:
            cols = []
            for p in r.primitives:
                cols.append(len(prim_ids))
                for t, c in p.sensing:
                    pair_col.setdefault((r.robot_id, t), len(pair_col))
                    raw.append((len(prim_ids), (r.robot_id, t), t, c))
                prim_ids.append(p.primitive_id)
            rows.append(tuple(cols))
        nx = len(prim_ids)
        edges = tuple((xc, nx + pair_col[pr], t, c) for xc, pr, t, c in raw)
        return WtaIndex(
            prim_ids=tuple(prim_ids),
            robot_rows=tuple(rows),
            pairs=tuple(sorted(pair_col, key=pair_col.__getitem__)),
            edges=edges,
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class MilpResult:
    """Solution of the MILP: chosen primitive per robot and timings."""

    chosen: dict[int, int]
    objective: float
    proven_optimal: bool
    build_time_s: float
    solve_time_s: float


def _choice(problem: TrackingProblem, idx: WtaIndex, x: npt.NDArray[np.float64]) -> dict[int, int]:
    """Robot -> primitive from x; a robot with no x set (zero gain) takes its first one."""
    chosen: dict[int, int] = {}
    for r, cols in zip(problem.robots, idx.robot_rows, strict=True):
        best = max(cols, key=lambda c: (x[c], -c))
        chosen[r.robot_id] = idx.prim_ids[best] if x[best] > 0.5 else idx.prim_ids[cols[0]]
    return chosen


def build_cvxpy(problem: TrackingProblem) -> tuple[cp.Problem, cp.Variable, WtaIndex]:
    """The source-of-truth cvxpy model of Eq. 3.1-3.2 (linearised)."""
    idx = WtaIndex.of(problem)
    nx, ny, nw = len(idx.prim_ids), len(idx.pairs), len(idx.edges)
    x = cp.Variable(nx, boolean=True)
    y = cp.Variable(ny, boolean=True) if ny else None
    cons = [cp.Constant(np.ones(len(cols))) @ x[list(cols)] <= 1 for cols in idx.robot_rows]
    objective: cp.Expression = cp.Constant(0.0)
    if y is not None:
        w = cp.Variable(nw)
        by_target: dict[int, list[int]] = {}
        for k, (rid, t) in enumerate(idx.pairs):
            del rid
            by_target.setdefault(t, []).append(k)
        cons += [cp.Constant(np.ones(len(ks))) @ y[ks] <= 1 for _, ks in sorted(by_target.items())]
        xcols = [e[0] for e in idx.edges]
        ycols = [e[1] - nx for e in idx.edges]
        cons += [w >= 0, w <= 1, w <= x[xcols], w <= y[ycols]]
        objective = cp.Constant(np.array([e[3] for e in idx.edges])) @ w
    return cp.Problem(cp.Maximize(objective), cons), x, idx


def solve_cvxpy(problem: TrackingProblem) -> MilpResult:
    """Solve the cvxpy model with HiGHS."""
    t0 = time.perf_counter()
    prob, x, idx = build_cvxpy(problem)
    t1 = time.perf_counter()
    prob.solve(solver=cp.HIGHS)  # type: ignore[no-untyped-call]  # cvxpy ships no hints here
    t2 = time.perf_counter()
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise TrackingError(f"WINNERTAKESALL MILP ended with status {prob.status}")
    xv = np.asarray(x.value, dtype=np.float64)
    return MilpResult(
        chosen=_choice(problem, idx, xv),
        objective=float(prob.value),
        proven_optimal=prob.status == cp.OPTIMAL,
        build_time_s=t1 - t0,
        solve_time_s=t2 - t1,
    )


def build_highs(problem: TrackingProblem) -> tuple[highspy.HighsLp, WtaIndex]:
    """The program of ``build_cvxpy`` in the tighter form (a), (b) of the module docstring."""
    idx = WtaIndex.of(problem)
    nx, ny, nw = len(idx.prim_ids), len(idx.pairs), len(idx.edges)
    n = nx + ny + nw
    starts: list[int] = [0]
    index: list[int] = []
    value: list[float] = []
    upper: list[float] = []
    for cols in idx.robot_rows:  # Eq. 3.1, one primitive per robot
        index += cols
        value += [1.0] * len(cols)
        starts.append(len(index))
        upper.append(1.0)
    by_target: dict[int, list[int]] = {}
    for k, (_, t) in enumerate(idx.pairs):
        by_target.setdefault(t, []).append(nx + k)
    for _, tcols in sorted(by_target.items()):  # Eq. 3.1, one robot per target
        index += tcols
        value += [1.0] * len(tcols)
        starts.append(len(index))
        upper.append(1.0)
    w_of_y: dict[int, list[int]] = {}
    for k, (xc, yc, _, _) in enumerate(idx.edges):  # w <= x
        index += [xc, nx + ny + k]
        value += [-1.0, 1.0]
        starts.append(len(index))
        upper.append(0.0)
        w_of_y.setdefault(yc, []).append(nx + ny + k)
    for yc, wcols in sorted(w_of_y.items()):  # sum of a robot's w for one target <= y
        index += [yc, *wcols]
        value += [-1.0] + [1.0] * len(wcols)
        starts.append(len(index))
        upper.append(0.0)
    lp = highspy.HighsLp()
    lp.num_col_ = n
    lp.num_row_ = len(upper)
    cost = np.zeros(n)
    cost[nx + ny :] = [e[3] for e in idx.edges]
    lp.col_cost_ = cost
    lp.col_lower_ = np.zeros(n)
    lp.col_upper_ = np.ones(n)
    lp.row_lower_ = np.full(len(upper), -highspy.kHighsInf)
    lp.row_upper_ = np.array(upper)
    lp.sense_ = highspy.ObjSense.kMaximize
    lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
    lp.a_matrix_.start_ = np.array(starts, dtype=np.int32)
    lp.a_matrix_.index_ = np.array(index, dtype=np.int32)
    lp.a_matrix_.value_ = np.array(value)
    lp.a_matrix_.num_col_ = n
    lp.a_matrix_.num_row_ = len(upper)
    integrality = [highspy.HighsVarType.kInteger] * nx  # y and w stay continuous, see (b)
    lp.integrality_ = integrality + [highspy.HighsVarType.kContinuous] * (ny + nw)
    return lp, idx


def solve_highs(problem: TrackingProblem) -> MilpResult:
    """Build the matrix directly and solve with HiGHS (the fast path)."""
    t0 = time.perf_counter()
    lp, idx = build_highs(problem)
    h = highspy.Highs()  # type: ignore[no-untyped-call]  # highspy's constructor is untyped
    h.setOptionValue("output_flag", False)
    h.passModel(lp)
    t1 = time.perf_counter()
    h.run()
    t2 = time.perf_counter()
    status = h.getModelStatus()
    if status != highspy.HighsModelStatus.kOptimal:
        raise TrackingError(
            f"WINNERTAKESALL MILP ended with status {h.modelStatusToString(status)}"
        )
    xv = np.asarray(h.getSolution().col_value, dtype=np.float64)
    return MilpResult(
        chosen=_choice(problem, idx, xv),
        objective=float(h.getInfo().objective_function_value),
        proven_optimal=True,
        build_time_s=t1 - t0,
        solve_time_s=t2 - t1,
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class OptimalSolver:
    """WINNERTAKESALL exactly, by ``solve_highs`` (registry name ``"optimal"``)."""

    def solve(self, problem: TrackingProblem) -> TrackingSolution:
        """Solve Eq. 3.1-3.2 to proven optimality."""
        t0 = time.perf_counter()
        res = solve_highs(problem)
        return solution_of(problem, res.chosen, t0, proven=res.proven_optimal)


def optimal_solver(options: SolverOptions) -> OptimalSolver:
    """The registry's factory (the optimum has no options)."""
    del options
    return OptimalSolver()
