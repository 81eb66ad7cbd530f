"""The IP of Dewan et al. 2013 (§III-C, Eq. 6–8) stated in cvxpy: the source of truth.

Variables are dense agents x goals and agents x agents 0-1 matrices, with every pair a problem
does not allow fixed to 0, so each constraint reads like its equation. The fast path
(:mod:`coordinator.ip_matrix`) builds the same program as a sparse matrix; tests check that
both reach the same objective.

Choices where the paper (which defers the full formulation to a report we do not have,
[24]) is not explicit, each also stated at its constraint:

* Objective (§III-C.1, Eq. 6): ``V/D`` summed over the x, y, z pairs plus ``ha/D``; without
  MAVs this is Eq. 1. Not "utility minus weighted cost": the paper uses V/D after [11].
* MAV goals (Eq. 6): y and z both range over all MAV frontiers M_f, whichever kind.
* Eq. 7 counts y and z: a passive MAV sent to a goal becomes active there and needs a watcher.
* Minimum distance (§III-C.3) within a layer (UGV-UGV goals, MAV-MAV goals), as
  ``x_a + x_b <= 1`` for goals closer than C: the same 0-1 points as the paper's
  ``d_ab + (2 - (x_a + x_b)) C >= C`` and a tighter LP relaxation.
* hp (§III-C.2): only the UGV a passive MAV follows can help it become active, and a passive
  MAV takes a goal exactly when helped. ha: an active MAV either takes a goal or rejoins
  one UGV (then follows it) or neither (stays active in place).
* Per UGV at most one transition (hp or ha) per iteration: §IV says every UGV ends an
  iteration "uniquely associated with a MAV", so a UGV launches or takes back one MAV at a
  time.
"""

from __future__ import annotations

import time

import cvxpy as cp
import numpy as np
from cvxpy.atoms.affine.binary_operators import multiply
from cvxpy.atoms.affine.sum import sum as cvx_sum

from coordinator.allocation_outcome import Allocation, finish_allocation
from coordinator.allocation_problem import AllocationProblem
from coordinator.allocation_terms import problem_terms

__all__ = ["solve_cvxpy"]


def solve_cvxpy(
    problem: AllocationProblem,
    *,
    visibility: bool = True,
    separation: bool = True,
    time_limit_s: float = 10.0,
    mip_rel_gap: float = 1e-9,
) -> Allocation:
    """Model Eq. 6–8 in cvxpy, solve with HiGHS, and return the allotment.

    Args:
        visibility: impose Eq. 7.
        separation: impose the minimum distance C between allotted goals.
    """
    t0 = time.perf_counter()
    t = problem_terms(problem)
    n_robots, n_goals = t.allowed.shape
    ids = problem.robot_ids
    if n_robots == 0 or n_goals == 0:
        goal_of: dict[str, int | None] = dict.fromkeys(ids)
        return finish_allocation(problem, goal_of, build_time_s=time.perf_counter() - t0)
    # go[i, j]: x_ij for a UGV row, y_ij for an active MAV row, z_ij for a passive MAV row.
    go = cp.Variable((n_robots, n_goals), boolean=True)
    # ha[k, i]: UGV k helps active MAV i become passive. hp[i]: passive MAV i is helped to
    # become active by the UGV it follows.
    ha = cp.Variable((n_robots, n_robots), boolean=True)
    hp = cp.Variable(n_robots, boolean=True)
    ugv = t.is_ugv.astype(float)
    passive = t.is_passive.astype(float)
    # follower[k, i] = 1 when passive MAV i follows UGV k.
    follower = np.zeros((n_robots, n_robots))
    for i in np.flatnonzero(t.is_passive):
        follower[t.leader[i], i] = 1.0
    goal_use = cvx_sum(go, axis=0)  # agents on each goal
    agent_moves = cvx_sum(go, axis=1)  # goals of each agent
    constraints = [
        multiply(~t.allowed, go) == 0,
        multiply(~t.recall_allowed, ha) == 0,
        multiply(1.0 - passive, hp) == 0,
        # Eq. 8: at most one goal per agent (an active MAV: a goal or ha, not both) ...
        agent_moves + cvx_sum(ha, axis=0) <= 1,
        # ... and at most one agent per goal.
        goal_use <= 1,
        # hp: a passive MAV takes a goal exactly when helped.
        multiply(passive, hp - agent_moves) == 0,
        # One transition per UGV per iteration.
        follower @ hp + cvx_sum(ha, axis=1) <= ugv,
    ]
    if separation and len(t.close_pairs):
        a, b = t.close_pairs[:, 0], t.close_pairs[:, 1]
        constraints.append(goal_use[a] + goal_use[b] <= 1)
    mav_goals = np.flatnonzero(t.goal_for_mav)
    if visibility and len(mav_goals):
        # Eq. 7 for every MAV goal j:
        #   sum_i (y_ij + z_ij) - sum_{(l,j) in FF} sum_k x_kl
        #       + sum_{(k,j) in CF} (sum_l x_kl - 1) <= 0
        mav_use = t.is_mav.astype(float) @ go  # y + z per goal
        ugv_goal_use = ugv @ go  # x per goal
        seen_from_goals = t.ff.T.astype(float) @ ugv_goal_use
        staying = t.cf.T.astype(float) @ (multiply(ugv, agent_moves) - ugv)
        constraints.append(
            mav_use[mav_goals] - seen_from_goals[mav_goals] + staying[mav_goals] <= 0
        )
    objective = cp.Maximize(cvx_sum(multiply(t.value, go)) + cvx_sum(multiply(t.recall_value, ha)))
    model = cp.Problem(objective, constraints)
    t1 = time.perf_counter()
    model.solve(  # type: ignore[no-untyped-call]  # cvxpy ships no hints here
        solver=cp.HIGHS,
        time_limit=float(time_limit_s),
        mip_rel_gap=float(mip_rel_gap),
    )
    t2 = time.perf_counter()
    if go.value is None or ha.value is None:
        chosen_goal_of: dict[str, int | None] = dict.fromkeys(ids)
        return finish_allocation(
            problem, chosen_goal_of, build_time_s=t1 - t0, solve_time_s=t2 - t1, terms=t
        )
    picked = np.asarray(go.value) > 0.5
    goal_of = {
        ids[i]: (int(np.argmax(picked[i])) if picked[i].any() else None) for i in range(n_robots)
    }
    back = np.asarray(ha.value) > 0.5
    recall = {ids[i]: ids[k] for k, i in zip(*np.nonzero(back), strict=True)}
    return finish_allocation(
        problem, goal_of, recall, build_time_s=t1 - t0, solve_time_s=t2 - t1, terms=t
    )
