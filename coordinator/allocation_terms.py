"""The coefficients of Eq. 6 and index sets of Eq. 7–8 (Dewan et al. 2013), derived once.

:func:`problem_terms` turns an :class:`~coordinator.allocation_problem.AllocationProblem`
into the arrays that every allocator and the brute-force oracle share, so they all optimise
the same Eq. 6 under the same Eq. 7–8: which agent may take which goal, the ``V/D`` value of
each pair, the ``ha`` recall values, each passive MAV's UGV, the goal pairs closer than ``C``
and the visibility pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coordinator.allocation_problem import AllocationProblem, BoolArray, FloatArray, IntArray

__all__ = ["ProblemTerms", "problem_terms"]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ProblemTerms:
    """Coefficients and index sets of Eq. 6–8, derived once from a problem.

    Attributes:
        allowed: agents x goals; the agent may take the goal (kinds match, cost finite).
        value: agents x goals; ``V(j) / max(D(i, j), floor)`` where allowed, else 0.
        recall_allowed: agents x agents; ``[k, i]`` UGV ``k`` may take back active MAV ``i``.
        recall_value: ``1 / max(rendezvous, floor)`` where recall is allowed, else 0.
        leader: per agent, the index of the UGV a passive MAV follows, else -1.
        close_pairs: ``(P, 2)`` goal index pairs ``a < b`` of the same layer closer than C.
        ff, cf: the visibility arrays (all false when not given).
    """

    is_ugv: BoolArray
    is_mav: BoolArray
    is_active: BoolArray
    is_passive: BoolArray
    goal_for_mav: BoolArray
    allowed: BoolArray
    value: FloatArray
    recall_allowed: BoolArray
    recall_value: FloatArray
    leader: IntArray
    close_pairs: IntArray
    ff: BoolArray
    cf: BoolArray


def problem_terms(problem: AllocationProblem) -> ProblemTerms:
    """The shared coefficients of Eq. 6 and index sets of Eq. 7–8 for ``problem``."""
    n_robots, n_goals = len(problem.robot_ids), len(problem.goals)
    is_ugv = np.array([k == "ugv" for k in problem.kinds], dtype=bool)
    is_mav = ~is_ugv
    states = problem.mav_states or tuple(None if u else "passive" for u in is_ugv)
    is_active = np.array([s == "active" for s in states], dtype=bool)
    is_passive = is_mav & ~is_active
    goal_for_mav = np.array([g.for_mav for g in problem.goals], dtype=bool)
    # Eq. 6: x pairs UGVs with UGV frontiers (U_f), y and z pair MAVs with MAV frontiers (M_f).
    kinds_match = is_mav[:, None] == goal_for_mav[None, :]
    allowed = kinds_match & np.isfinite(problem.costs_m)
    utility = np.ones(n_goals) if problem.utility is None else problem.utility
    # §III-C, Eq. 1 and Eq. 6: the objective is utility per unit distance, V(j) / D(i, j), not
    # utility minus weighted cost: the paper takes V/D from Sawhney et al. [11], who found it
    # better than other combinations of visibility gain and distance. D is floored so that a
    # goal at the robot's own position is not worth infinity.
    with np.errstate(divide="ignore", invalid="ignore"):
        value = np.where(
            allowed, utility[None, :] / np.maximum(problem.costs_m, problem.cost_floor_m), 0.0
        )
    if problem.rendezvous_m is None:
        recall_allowed = np.zeros((n_robots, n_robots), dtype=bool)
        recall_value = np.zeros((n_robots, n_robots))
    else:
        recall_allowed = is_ugv[:, None] & is_active[None, :] & np.isfinite(problem.rendezvous_m)
        with np.errstate(divide="ignore"):
            recall_value = np.where(
                recall_allowed, 1.0 / np.maximum(problem.rendezvous_m, problem.cost_floor_m), 0.0
            )
    index = {r: i for i, r in enumerate(problem.robot_ids)}
    leader = np.full(n_robots, -1, dtype=np.intp)
    for i in np.flatnonzero(is_passive):
        name = problem.follows[i] if problem.follows else None
        if name is not None:
            leader[i] = index[name]
    ff = (
        np.zeros((n_goals, n_goals), dtype=bool)
        if problem.ff_visible is None
        else problem.ff_visible
    )
    cf = (
        np.zeros((n_robots, n_goals), dtype=bool)
        if problem.cf_visible is None
        else problem.cf_visible
    )
    return ProblemTerms(
        is_ugv=is_ugv,
        is_mav=is_mav,
        is_active=is_active,
        is_passive=is_passive,
        goal_for_mav=goal_for_mav,
        allowed=allowed,
        value=value,
        recall_allowed=recall_allowed,
        recall_value=recall_value,
        leader=leader,
        close_pairs=_close_pairs(problem, goal_for_mav),
        ff=ff,
        cf=cf,
    )


def _close_pairs(problem: AllocationProblem, goal_for_mav: BoolArray) -> IntArray:
    """Goal pairs of the same layer closer than C (§III-C.3 "Minimum Distance").

    The paper states the constraint for UGV frontiers; its reason (V(j) does not subtract the
    overlap of two neighbouring goals) holds for any one sensor, so it is applied to pairs of
    UGV goals and to pairs of MAV goals, never across layers (floor and elevated views do not
    overlap).
    """
    n = len(problem.goals)
    if problem.min_separation_m <= 0 or n < 2:
        return np.zeros((0, 2), dtype=np.intp)
    if problem.goal_distances_m is None:
        # Candidates from a k-d tree (thousands of goals on a building map: an n x n
        # distance matrix took most of an iteration), decided by the same norm as before.
        from scipy.spatial import cKDTree  # here: most runs never need it (import time)

        xy = np.array([g.xy_m for g in problem.goals], dtype=np.float64)
        reach = problem.min_separation_m * (1 + 1e-9)  # a superset: the tree's own rounding
        near = cKDTree(xy).query_pairs(reach, output_type="ndarray")
        a, b = near[:, 0].astype(np.intp), near[:, 1].astype(np.intp)
        dist = np.linalg.norm(xy[a] - xy[b], axis=1)
        keep = (goal_for_mav[a] == goal_for_mav[b]) & (dist < problem.min_separation_m)
        pairs = np.stack([a[keep], b[keep]], axis=1)
        return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))].astype(np.intp)
    dist = problem.goal_distances_m
    same_layer = goal_for_mav[:, None] == goal_for_mav[None, :]
    a, b = np.nonzero(np.triu(same_layer & (dist < problem.min_separation_m), k=1))
    return np.stack([a, b], axis=1).astype(np.intp)
