"""What an allotment means (Dewan et al. 2013 §III-C): the :class:`Allocation` and its checks.

An allocator decides a goal per agent and the MAVs to recall; :func:`finish_allocation` adds
what follows from that (the ``hp`` launches, a watching UGV per MAV goal, the Eq. 6
objective). :func:`objective_value` scores an allotment and :func:`violations` checks an
:class:`Allocation` against every constraint of Eq. 7–8, §III-C.3 and the state transitions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from coordinator.allocation_problem import AllocationError, AllocationProblem
from coordinator.allocation_terms import ProblemTerms, problem_terms

__all__ = ["Allocation", "finish_allocation", "objective_value", "violations"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Allocation:
    """What an allocator decided.

    Attributes:
        goal_of: index into ``problem.goals`` per robot id, None for "no goal" (a UGV without
            a goal stays where it is; it may be the watcher of a MAV, Eq. 7).
        recall: ``ha`` of §III-C.2: active MAV id -> the UGV id it rejoins (becomes passive and
            follows).
        launch: ``hp`` of §III-C.2: passive MAV id -> the UGV id (the one it follows) that
            helps it become active; exactly the passive MAVs that got a goal.
        watcher_of: MAV id with a goal -> a UGV id that sees it at that goal (Eq. 7), either
            from the UGV's own goal or from where the UGV stays.
        objective: Eq. 6 (Eq. 1 without MAVs) of this allotment; NaN if not computed.
        build_time_s: time to build the model (seconds).
        solve_time_s: time the solver took (seconds).
    """

    goal_of: dict[str, int | None]
    recall: dict[str, str] = field(default_factory=dict)
    launch: dict[str, str] = field(default_factory=dict)
    watcher_of: dict[str, str] = field(default_factory=dict)
    objective: float = math.nan
    build_time_s: float = 0.0
    solve_time_s: float = 0.0

    def mav_state_after(self, problem: AllocationProblem) -> dict[str, str]:
        """Each MAV's state once this allocation is carried out (§III-C.2 transitions)."""
        after: dict[str, str] = {}
        for i, robot in enumerate(problem.robot_ids):
            if problem.kinds[i] != "mav":
                continue
            state = problem.mav_states[i] if problem.mav_states else None
            if self.goal_of.get(robot) is not None:
                after[robot] = "active"
            elif robot in self.recall:
                after[robot] = "passive"
            else:
                after[robot] = state or "passive"
        return after


def objective_value(
    problem: AllocationProblem, goal_of: dict[str, int | None], recall: dict[str, str]
) -> float:
    """Eq. 6 (Eq. 1 without MAVs) of an allotment: sum of V/D plus the ``ha`` terms."""
    terms = problem_terms(problem)
    return _objective(problem, terms, goal_of, recall)


def _objective(
    problem: AllocationProblem,
    terms: ProblemTerms,
    goal_of: dict[str, int | None],
    recall: dict[str, str],
) -> float:
    index = {r: i for i, r in enumerate(problem.robot_ids)}
    total = 0.0
    for robot, goal in goal_of.items():
        if goal is not None:
            total += float(terms.value[index[robot], goal])
    for mav, ugv in recall.items():
        total += float(terms.recall_value[index[ugv], index[mav]])
    return total


def finish_allocation(
    problem: AllocationProblem,
    goal_of: dict[str, int | None],
    recall: dict[str, str] | None = None,
    *,
    build_time_s: float = 0.0,
    solve_time_s: float = 0.0,
    terms: ProblemTerms | None = None,
) -> Allocation:
    """An :class:`Allocation` from an allotment: adds ``launch``, ``watcher_of``, objective."""
    terms = problem_terms(problem) if terms is None else terms
    recall = {} if recall is None else recall
    ids = problem.robot_ids
    for robot, goal in goal_of.items():
        if goal is not None and not 0 <= goal < len(problem.goals):
            raise AllocationError(f"goal_of[{robot!r}] = {goal} is not an index into goals")
    launch = _launches(problem, terms, goal_of)
    watcher_of: dict[str, str] = {}
    for i in np.flatnonzero(terms.is_mav):
        goal = goal_of.get(ids[i])
        if goal is not None:
            watcher = _watcher(problem, terms, goal_of, goal)
            if watcher is not None:
                watcher_of[ids[i]] = watcher
    return Allocation(
        goal_of=dict(goal_of),
        recall=dict(recall),
        launch=launch,
        watcher_of=watcher_of,
        objective=_objective(problem, terms, goal_of, recall),
        build_time_s=build_time_s,
        solve_time_s=solve_time_s,
    )


def _launches(
    problem: AllocationProblem, terms: ProblemTerms, goal_of: dict[str, int | None]
) -> dict[str, str]:
    """``hp`` of §III-C.2: each passive MAV with a goal -> the UGV it follows."""
    ids = problem.robot_ids
    return {
        ids[i]: ids[int(terms.leader[i])]
        for i in np.flatnonzero(terms.is_passive)
        if goal_of.get(ids[i]) is not None
    }


def _watcher(
    problem: AllocationProblem, terms: ProblemTerms, goal_of: dict[str, int | None], goal: int
) -> str | None:
    """A UGV that sees a MAV at ``goal``: from its allotted goal (FF), else staying (CF)."""
    ugvs = [i for i in range(len(problem.robot_ids)) if terms.is_ugv[i]]
    for k in ugvs:
        own = goal_of.get(problem.robot_ids[k])
        if own is not None and terms.ff[own, goal]:
            return problem.robot_ids[k]
    for k in ugvs:
        if goal_of.get(problem.robot_ids[k]) is None and terms.cf[k, goal]:
            return problem.robot_ids[k]
    return None


def violations(
    problem: AllocationProblem,
    allocation: Allocation,
    *,
    visibility: bool = True,
    terms: ProblemTerms | None = None,
) -> list[str]:
    """Every constraint of Eq. 7–8, §III-C.3 and the transitions that ``allocation`` breaks.

    Args:
        visibility: check Eq. 7 (off for allocators that ignore it, such as ``nearest``).

    Returns:
        One message per violation; empty when the allotment is feasible.
    """
    terms = problem_terms(problem) if terms is None else terms
    ids = problem.robot_ids
    index = {r: i for i, r in enumerate(ids)}
    found: list[str] = []
    goal_of = allocation.goal_of
    if set(goal_of) != set(ids):
        found.append(f"goal_of must name every robot exactly: {sorted(goal_of)} vs {sorted(ids)}")
        return found
    out = [r for r, g in goal_of.items() if g is not None and not 0 <= g < len(problem.goals)]
    if out:
        return [f"{r}: goal {goal_of[r]} out of range" for r in out]
    holder: dict[int, str] = {}
    for robot, goal in goal_of.items():
        if goal is None:
            continue
        if not terms.allowed[index[robot], goal]:
            found.append(f"{robot}: goal {goal} is of the wrong kind or unreachable")
        if goal in holder:
            found.append(f"Eq. 8: goal {goal} allotted to {holder[goal]} and {robot}")
        holder[goal] = robot
    for a, b in terms.close_pairs:
        if int(a) in holder and int(b) in holder:
            found.append(f"min distance: goals {a} and {b} are closer than C")
    if visibility:
        for goal, robot in holder.items():
            if problem.goals[goal].for_mav and _watcher(problem, terms, goal_of, goal) is None:
                found.append(f"Eq. 7: no UGV sees {robot} at goal {goal}")
    transitions = dict.fromkeys((ids[k] for k in np.flatnonzero(terms.is_ugv)), 0)
    for mav, ugv in allocation.recall.items():
        if mav not in index or ugv not in index:
            found.append(f"recall {mav} -> {ugv}: unknown robot")
            continue
        if not terms.recall_allowed[index[ugv], index[mav]]:
            found.append(f"recall {mav} -> {ugv}: only an active MAV can rejoin a reachable UGV")
        elif goal_of[mav] is not None:
            found.append(f"recall {mav}: a recalled MAV cannot also take goal {goal_of[mav]}")
        else:
            transitions[ugv] += 1
    expected_launch = _launches(problem, terms, goal_of)
    if allocation.launch != expected_launch:
        found.append(f"hp: launch must be {expected_launch}, got {allocation.launch}")
    for ugv in expected_launch.values():
        transitions[ugv] += 1
    for ugv, count in transitions.items():
        if count > 1:
            found.append(f"transitions: UGV {ugv} helps {count} MAVs change state (at most 1)")
    return found
