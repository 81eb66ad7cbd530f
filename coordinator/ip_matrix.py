"""The IP of Dewan et al. 2013 (Eq. 6–8) built directly as a sparse matrix and solved by HiGHS.

This is the fast path of :class:`coordinator.ip.IpAllocator`; :mod:`coordinator.ip_model`
states the same program in cvxpy and is the source of truth (tests compare the two).
Only the agent-goal pairs a problem allows get a column, so the model stays as small as the
reachable pairs.

Columns, in order: one ``go`` per allowed (agent, goal) pair — ``x_ij`` for a UGV, ``y_ij``
for an active MAV, ``z_ij`` for a passive MAV (§III-C.2) —, one ``ha_ki`` per allowed
(UGV, active MAV) pair, one ``hp_i`` per passive MAV that has an allowed goal (its helper is
the UGV it follows). Rows: see :func:`build_matrix`.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import highspy
import numpy as np
import numpy.typing as npt
from scipy import sparse

from coordinator.allocation_outcome import Allocation, finish_allocation
from coordinator.allocation_problem import AllocationProblem
from coordinator.allocation_terms import ProblemTerms, problem_terms

__all__ = ["MatrixModel", "build_matrix", "solve_matrix"]

IntArray = npt.NDArray[np.intp]
FloatArray = npt.NDArray[np.float64]

#: An LP value this close to 0 or 1 counts as integral (coefficients and bounds are integers,
#: so the rounded point satisfies every row exactly).
_INTEGRAL_TOL = 1e-9


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class MatrixModel:
    """``max c.v  s.t.  row_lower <= A v <= row_upper,  v binary`` with its column meaning."""

    cost: FloatArray
    matrix: sparse.csc_matrix
    row_lower: FloatArray
    row_upper: FloatArray
    go_robot: IntArray
    go_goal: IntArray
    ha_ugv: IntArray
    ha_mav: IntArray
    hp_mav: IntArray


class _Rows:
    """Blocks of constraint rows gathered as COO triplets, with their bounds."""

    def __init__(self) -> None:
        self.rows: list[IntArray] = []
        self.cols: list[IntArray] = []
        self.vals: list[FloatArray] = []
        self.lower: list[FloatArray] = []
        self.upper: list[FloatArray] = []
        self.base = 0

    def add(self, row: IntArray, col: IntArray, value: FloatArray | float) -> None:
        """Entries of the block being built (rows numbered from 0 within the block)."""
        row = np.asarray(row, dtype=np.intp)
        self.rows.append(self.base + row)
        self.cols.append(np.asarray(col, dtype=np.intp))
        self.vals.append(np.broadcast_to(np.asarray(value, dtype=np.float64), row.shape))

    def close(self, n: int, lower: FloatArray | float, upper: FloatArray | float) -> None:
        """End the block: ``n`` rows with these bounds."""
        self.lower.append(np.broadcast_to(np.asarray(lower, dtype=np.float64), (n,)))
        self.upper.append(np.broadcast_to(np.asarray(upper, dtype=np.float64), (n,)))
        self.base += n


def build_matrix(
    problem: AllocationProblem,
    terms: ProblemTerms | None = None,
    *,
    visibility: bool = True,
    separation: bool = True,
) -> MatrixModel:
    """The sparse 0-1 program of Eq. 6–8 for ``problem``.

    Args:
        visibility: impose Eq. 7 (off: the relaxed program of the experiment).
        separation: impose the minimum distance C between allotted goals.
    """
    terms = problem_terms(problem) if terms is None else terms
    if not separation:
        terms = dataclasses.replace(terms, close_pairs=np.zeros((0, 2), dtype=np.intp))
    n_robots, n_goals = terms.allowed.shape
    go_robot, go_goal = (a.astype(np.intp) for a in np.nonzero(terms.allowed))
    ha_ugv, ha_mav = (a.astype(np.intp) for a in np.nonzero(terms.recall_allowed))
    has_goal = terms.allowed.any(axis=1)
    hp_mav = np.flatnonzero(terms.is_passive & has_goal).astype(np.intp)
    n_go, n_ha, n_hp = len(go_robot), len(ha_ugv), len(hp_mav)
    go_cols = np.arange(n_go)
    ha_cols = n_go + np.arange(n_ha)
    hp_cols = n_go + n_ha + np.arange(n_hp)
    b = _Rows()
    # Eq. 8, per agent: at most one goal; an active MAV takes a goal or rejoins a UGV (ha),
    # not both.
    b.add(go_robot, go_cols, 1.0)
    b.add(ha_mav, ha_cols, 1.0)
    b.close(n_robots, -np.inf, 1.0)
    # Eq. 8, per goal: at most one agent.
    b.add(go_goal, go_cols, 1.0)
    b.close(n_goals, -np.inf, 1.0)
    # §III-C.3 minimum distance, linearised as x_a + x_b <= 1 for goals closer than C.
    pairs = terms.close_pairs
    if len(pairs):
        pair_of_goal = sparse.csr_matrix(
            (np.ones(2 * len(pairs)), (np.repeat(np.arange(len(pairs)), 2), pairs.ravel())),
            shape=(len(pairs), n_goals),
        )
        goal_of_col = sparse.csr_matrix((np.ones(n_go), (go_goal, go_cols)), shape=(n_goals, n_go))
        block = (pair_of_goal @ goal_of_col).tocoo()
        b.add(block.row, block.col, block.data)
    b.close(len(pairs), -np.inf, 1.0)
    if visibility:
        _visibility_rows(terms, go_robot, go_goal, b)
    # §III-C.2 hp: a passive MAV takes a goal exactly when the UGV it follows helps it become
    # active.
    hp_row = np.arange(n_hp)
    b.add(hp_row, hp_cols, 1.0)
    row_of_mav = np.full(n_robots, -1, dtype=np.intp)
    row_of_mav[hp_mav] = hp_row
    passive_go = row_of_mav[go_robot] >= 0
    b.add(row_of_mav[go_robot[passive_go]], go_cols[passive_go], -1.0)
    b.close(n_hp, 0.0, 0.0)
    # Transitions per UGV: at most one (hp or ha) per iteration; see coordinator.ip_model.
    b.add(terms.leader[hp_mav], hp_cols, 1.0)
    b.add(ha_ugv, ha_cols, 1.0)
    b.close(n_robots, -np.inf, np.where(terms.is_ugv, 1.0, 0.0))
    matrix = sparse.csc_matrix(
        (np.concatenate(b.vals), (np.concatenate(b.rows), np.concatenate(b.cols))),
        shape=(b.base, n_go + n_ha + n_hp),
    )
    cost = np.concatenate(
        [terms.value[go_robot, go_goal], terms.recall_value[ha_ugv, ha_mav], np.zeros(n_hp)]
    )
    return MatrixModel(
        cost=cost,
        matrix=matrix,
        row_lower=np.concatenate(b.lower),
        row_upper=np.concatenate(b.upper),
        go_robot=go_robot,
        go_goal=go_goal,
        ha_ugv=ha_ugv,
        ha_mav=ha_mav,
        hp_mav=hp_mav,
    )


def _visibility_rows(terms: ProblemTerms, go_robot: IntArray, go_goal: IntArray, b: _Rows) -> None:
    """Eq. 7 for every MAV goal ``j`` that some MAV may take.

    ``sum_i y_ij + z_ij  -  sum_{(l,j) in FF} sum_k x_kl  +  sum_{(k,j) in CF} (sum_l x_kl - 1)
    <= 0``: the coefficient of ``x_kl`` in row ``j`` is ``-FF[l, j] + CF[k, j]``, and the
    constant ``-|{k: (k, j) in CF}|`` moves to the right-hand side. The paper writes it for
    y (active MAVs); a passive MAV sent to a goal becomes active there and needs the same
    watcher, so z is counted too (§III-C.3 mentions "one of three visibility constraints";
    this is our reading of the other two).
    """
    mav_goals = np.flatnonzero(terms.goal_for_mav & terms.allowed.any(axis=0))
    row_of_goal = np.full(terms.allowed.shape[1], -1, dtype=np.intp)
    row_of_goal[mav_goals] = np.arange(len(mav_goals))
    go_cols = np.arange(len(go_robot))
    mav_var = terms.is_mav[go_robot]
    b.add(row_of_goal[go_goal[mav_var]], go_cols[mav_var], 1.0)
    ugv_var = ~mav_var
    coeff = terms.cf[go_robot[ugv_var]][:, mav_goals].astype(np.float64) - terms.ff[
        go_goal[ugv_var]
    ][:, mav_goals].astype(np.float64)
    var_i, goal_i = np.nonzero(coeff)
    b.add(goal_i, go_cols[ugv_var][var_i], coeff[var_i, goal_i])
    b.close(len(mav_goals), -np.inf, terms.cf[:, mav_goals].sum(axis=0).astype(np.float64))


def solve_matrix(
    problem: AllocationProblem,
    *,
    visibility: bool = True,
    separation: bool = True,
    time_limit_s: float = 10.0,
    mip_rel_gap: float = 1e-9,
    presolve: bool = False,
    lp_first: bool = True,
) -> Allocation:
    """Build and solve the matrix form; the allotment with build and solve times.

    Args:
        presolve: run HiGHS's presolve and symmetry detection (off by default, see below).
        lp_first: solve the LP relaxation first and stop if it is integral (see below).
    """
    t0 = time.perf_counter()
    terms = problem_terms(problem)
    model = build_matrix(problem, terms, visibility=visibility, separation=separation)
    n_cols = len(model.cost)
    if n_cols == 0:
        goal_of: dict[str, int | None] = dict.fromkeys(problem.robot_ids)
        t1 = time.perf_counter()
        return finish_allocation(problem, goal_of, build_time_s=t1 - t0, terms=terms)
    h = highspy.Highs()  # type: ignore[no-untyped-call]  # highspy ships no stubs
    h.setOptionValue("output_flag", False)
    h.setOptionValue("time_limit", float(time_limit_s))
    h.setOptionValue("mip_rel_gap", float(mip_rel_gap))
    # These programs are small (a few hundred rows and columns): HiGHS's presolve and
    # symmetry detection cost more than they save. bench_ip.py (8 agents, 100 goals, plain
    # MIP) measured median solves of 18-25 ms without them against 50-110 ms with them, with
    # the same objectives; it prints the ratio against HiGHS's defaults on every run.
    if not presolve:
        h.setOptionValue("presolve", "off")
        h.setOptionValue("mip_detect_symmetry", False)
    a = model.matrix
    first_type = highspy.HighsVarType.kContinuous if lp_first else highspy.HighsVarType.kInteger
    h.passModel(
        n_cols,
        a.shape[0],
        a.nnz,
        int(highspy.MatrixFormat.kColwise),
        int(highspy.ObjSense.kMaximize),
        0.0,
        model.cost,
        np.zeros(n_cols),
        np.ones(n_cols),
        model.row_lower,
        model.row_upper,
        a.indptr.astype(np.int32),
        a.indices.astype(np.int32),
        a.data.astype(np.float64),
        np.full(n_cols, int(first_type), dtype=np.int32),
    )
    t1 = time.perf_counter()
    # The LP relaxation first: when its optimal vertex is already 0-1 it is the optimum of
    # the integer program (an upper bound that is attained), which bench_ip.py finds in
    # about three instances out of four at 8 agents / 100 goals (median 1-6 ms instead of
    # 44-58 ms for branch and cut). Otherwise the same model is solved as a MIP.
    h.run()
    values = np.asarray(h.getSolution().col_value)
    lp_optimal = h.getModelStatus() == highspy.HighsModelStatus.kOptimal
    integral = bool(np.all(np.abs(values - np.round(values)) <= _INTEGRAL_TOL))
    if lp_first and not (lp_optimal and integral):
        h.changeColsIntegrality(
            n_cols,
            np.arange(n_cols, dtype=np.int32),
            np.full(n_cols, int(highspy.HighsVarType.kInteger), dtype=np.int32),
        )
        h.run()
        values = np.asarray(h.getSolution().col_value)
    chosen = values > 0.5
    t2 = time.perf_counter()
    return decode(problem, terms, model, chosen, build_time_s=t1 - t0, solve_time_s=t2 - t1)


def decode(
    problem: AllocationProblem,
    terms: ProblemTerms,
    model: MatrixModel,
    chosen: npt.NDArray[np.bool_],
    *,
    build_time_s: float,
    solve_time_s: float,
) -> Allocation:
    """The :class:`Allocation` that a 0-1 column vector of ``model`` stands for."""
    ids = problem.robot_ids
    n_go, n_ha = len(model.go_robot), len(model.ha_ugv)
    goal_of: dict[str, int | None] = dict.fromkeys(ids)
    for c in np.flatnonzero(chosen[:n_go]):
        goal_of[ids[model.go_robot[c]]] = int(model.go_goal[c])
    recall = {
        ids[model.ha_mav[c]]: ids[model.ha_ugv[c]]
        for c in np.flatnonzero(chosen[n_go : n_go + n_ha])
    }
    return finish_allocation(
        problem,
        goal_of,
        recall,
        build_time_s=build_time_s,
        solve_time_s=solve_time_s,
        terms=terms,
    )
