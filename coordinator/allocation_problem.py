"""The allocation problem of Dewan et al. 2013 §III-C as plain data, and what it means.

One :class:`AllocationProblem` carries everything an allocator needs: agents (UGVs and MAVs,
each MAV passive or active and the UGV it follows), candidate goals of three kinds, the
utility ``V(j)`` of every goal, the path cost ``D(i, j)`` of every agent to every goal, the
visibility pairs of Eq. 7 (FF and CF), the minimum distance ``C`` between allotted goals and
the cost of an active MAV rejoining a UGV (the ``ha`` term of Eq. 6).

:func:`problem_terms` turns it into the coefficients and index sets that every allocator and
the brute-force oracle share, so they all optimise the same Eq. 6 under the same Eq. 7–8;
:func:`violations` checks an :class:`Allocation` against every constraint and
:func:`objective_value` scores it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from coordinator.errors import CoordinatorError
from protocol.messages.fleet import AGENT_KINDS

__all__ = [
    "GOAL_KINDS",
    "MAV_STATES",
    "Allocation",
    "AllocationError",
    "AllocationProblem",
    "Goal",
    "ProblemTerms",
    "finish_allocation",
    "objective_value",
    "problem_terms",
    "violations",
]

#: Goal kinds: a UGV frontier (floor), a frontier on the unmapped contour of an elevated blob
#: the MAVs are mapping (§III-B "active MAV frontier"), and the boundary of an elevated region
#: detected by sonar but not mapped yet (§III-B "Passive MAV Frontiers").
GOAL_KINDS = ("ugv", "mav_active", "mav_passive")
#: §III-B: a MAV follows its UGV (passive) until it is sent to map an elevated region (active).
MAV_STATES = ("passive", "active")

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]


class AllocationError(CoordinatorError):
    """An allocation problem is inconsistent (shapes, NaN costs, unknown kinds or UGVs)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Goal:
    """A candidate goal: a grid cell on a frontier.

    Attributes:
        kind: one of :data:`GOAL_KINDS`; UGVs take ``"ugv"`` goals, MAVs the two MAV kinds.
    """

    frontier_id: int
    cell: tuple[int, int]
    xy_m: tuple[float, float]
    kind: str = "ugv"

    def __post_init__(self) -> None:
        if self.kind not in GOAL_KINDS:
            raise AllocationError(f"goal kind must be one of {GOAL_KINDS}, got {self.kind!r}")

    @property
    def for_mav(self) -> bool:
        """Whether a MAV (rather than a UGV) would go to this goal."""
        return self.kind != "ugv"


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class AllocationProblem:
    """Agents x goals, with everything Eq. 6–8 of Dewan et al. 2013 need.

    Only the first four fields are required; the defaults give the homogeneous problem of
    Eq. 1 (every goal worth 1, no separation, no MAVs).

    Attributes:
        robot_ids: agent ids, unique.
        kinds: ``"ugv"`` or ``"mav"`` per agent.
        goals: candidate goals (:class:`Goal`, each with its kind).
        costs_m: ``D(i, j)``, agents x goals path length in metres; ``inf`` = unreachable.
            A UGV's cost to a MAV goal (and the reverse) is ignored: kinds never mix.
        utility: ``V(j)`` per goal (>= 0, e.g. unknown cells the relevant sensor would see);
            None: 1 for every goal.
        mav_states: per agent, ``"passive"``/``"active"`` for a MAV and None for a UGV;
            ``()``: every MAV passive.
        follows: per agent, the id of the UGV a MAV follows (required for a passive MAV,
            optional for an active one), None for a UGV; ``()``: nobody follows anybody.
        ff_visible: goals x goals; ``[l, j]`` true when a UGV standing at UGV goal ``l`` sees
            a MAV at MAV goal ``j`` (within range and line of sight: the FF pairs of Eq. 7).
            None: no pairs.
        cf_visible: agents x goals; ``[k, j]`` true when UGV ``k`` at its current position
            sees a MAV at MAV goal ``j`` (the CF pairs of Eq. 7). None: no pairs.
        min_separation_m: ``C`` of §III-C.3: two allotted goals of the same layer closer than
            this are not allowed together. 0 switches the constraint off.
        goal_distances_m: goals x goals distance used against ``C``; None: straight-line
            distance between ``Goal.xy_m``.
        rendezvous_m: agents x agents; ``[k, i]`` the distance active MAV ``i`` flies to
            rejoin UGV ``k`` (``D(i, j)`` of the ``ha`` term of Eq. 6); ``inf`` = cannot.
            Required when a MAV is active.
        cost_floor_m: distances below this count as this in ``V/D`` (a goal under the robot
            would otherwise be worth infinity).
    """

    robot_ids: tuple[str, ...]
    kinds: tuple[str, ...]
    goals: tuple[Goal, ...]
    costs_m: FloatArray
    utility: FloatArray | None = None
    mav_states: tuple[str | None, ...] = ()
    follows: tuple[str | None, ...] = ()
    ff_visible: BoolArray | None = None
    cf_visible: BoolArray | None = None
    min_separation_m: float = 0.0
    goal_distances_m: FloatArray | None = None
    rendezvous_m: FloatArray | None = None
    cost_floor_m: float = 0.1

    def __post_init__(self) -> None:
        n_robots, n_goals = len(self.robot_ids), len(self.goals)
        shape = (n_robots, n_goals)
        if self.costs_m.shape != shape:
            raise AllocationError(f"costs_m must have shape {shape}, got {self.costs_m.shape}")
        if len(self.kinds) != n_robots:
            raise AllocationError("kinds must give one kind per robot")
        if bool(np.isnan(self.costs_m).any()) or bool((self.costs_m < 0).any()):
            raise AllocationError("costs_m must be >= 0 or inf, never NaN")
        if len(set(self.robot_ids)) != n_robots:
            raise AllocationError(f"robot_ids must be unique, got {self.robot_ids}")
        for i, kind in enumerate(self.kinds):
            if kind not in AGENT_KINDS:
                raise AllocationError(f"kinds[{i}] must be one of {AGENT_KINDS}, got {kind!r}")
        self._check_mavs()
        if self.utility is not None:
            if self.utility.shape != (n_goals,):
                raise AllocationError(
                    f"utility must have shape ({n_goals},), got {self.utility.shape}"
                )
            if not bool(np.isfinite(self.utility).all()) or bool((self.utility < 0).any()):
                raise AllocationError("utility must be finite and >= 0 for every goal")
        self._check_visibility()
        if not (math.isfinite(self.min_separation_m) and self.min_separation_m >= 0):
            raise AllocationError(
                f"min_separation_m must be a finite number >= 0, got {self.min_separation_m}"
            )
        if not (math.isfinite(self.cost_floor_m) and self.cost_floor_m > 0):
            raise AllocationError(
                f"cost_floor_m must be a finite number > 0, got {self.cost_floor_m}"
            )
        _check_square("goal_distances_m", self.goal_distances_m, n_goals)
        _check_square("rendezvous_m", self.rendezvous_m, n_robots)
        if self.rendezvous_m is None and "active" in self.mav_states:
            raise AllocationError(
                "rendezvous_m must be given when a MAV is active (the ha term of Eq. 6 needs "
                "the distance from each active MAV to each UGV)"
            )

    def _check_mavs(self) -> None:
        n_robots = len(self.robot_ids)
        for name in ("mav_states", "follows"):
            value = getattr(self, name)
            if value and len(value) != n_robots:
                raise AllocationError(
                    f"{name} must give one entry per robot ({n_robots}), got {len(value)}"
                )
        ugvs = {r for r, k in zip(self.robot_ids, self.kinds, strict=True) if k == "ugv"}
        for i, (robot, kind) in enumerate(zip(self.robot_ids, self.kinds, strict=True)):
            state = self.mav_states[i] if self.mav_states else None
            leader = self.follows[i] if self.follows else None
            if kind == "ugv":
                if state is not None or leader is not None:
                    raise AllocationError(
                        f"UGV {robot!r} must have mav_state None and follows None, got "
                        f"{state!r} and {leader!r}"
                    )
                continue
            if self.mav_states and state not in MAV_STATES:
                raise AllocationError(
                    f"mav_states[{i}] of MAV {robot!r} must be one of {MAV_STATES}, got {state!r}"
                )
            if leader is not None and leader not in ugvs:
                raise AllocationError(
                    f"MAV {robot!r} follows {leader!r}, which is not a UGV of this problem "
                    f"(UGVs: {sorted(ugvs)})"
                )
            if leader is None and (state or "passive") == "passive":
                raise AllocationError(
                    f"passive MAV {robot!r} must follow a UGV: set follows[{i}] to its id"
                )

    def _check_visibility(self) -> None:
        for_mav = np.array([g.for_mav for g in self.goals], dtype=bool)
        is_ugv = np.array([k == "ugv" for k in self.kinds], dtype=bool)
        checks = (
            ("ff_visible", self.ff_visible, ~for_mav, "a UGV goal l"),
            ("cf_visible", self.cf_visible, is_ugv, "a UGV k"),
        )
        for name, array, rows_ok, who in checks:
            if array is None:
                continue
            shape = (len(rows_ok), len(self.goals))
            if array.shape != shape or array.dtype != np.bool_:
                raise AllocationError(
                    f"{name} must be a bool array of shape {shape}, got {array.dtype} {array.shape}"
                )
            if bool(array[~rows_ok].any()) or bool(array[:, ~for_mav].any()):
                raise AllocationError(
                    f"{name}[{who[-1]}, j] may be true only for {who} and a MAV goal j"
                )

    @property
    def has_mavs(self) -> bool:
        """Whether any agent is a MAV (else the homogeneous form, Eq. 1)."""
        return "mav" in self.kinds


def _check_square(name: str, array: FloatArray | None, n: int) -> None:
    if array is None:
        return
    if array.shape != (n, n):
        raise AllocationError(f"{name} must have shape {(n, n)}, got {array.shape}")
    if bool(np.isnan(array).any()) or bool((array < 0).any()):
        raise AllocationError(f"{name} must be >= 0 or inf, never NaN")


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
        xy = np.array([g.xy_m for g in problem.goals], dtype=np.float64)
        dist = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=2)
    else:
        dist = problem.goal_distances_m
    same_layer = goal_for_mav[:, None] == goal_for_mav[None, :]
    a, b = np.nonzero(np.triu(same_layer & (dist < problem.min_separation_m), k=1))
    return np.stack([a, b], axis=1).astype(np.intp)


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
    launch = {
        ids[i]: ids[int(terms.leader[i])]
        for i in np.flatnonzero(terms.is_passive)
        if goal_of.get(ids[i]) is not None
    }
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
    expected_launch = {
        ids[i]: ids[int(terms.leader[i])]
        for i in np.flatnonzero(terms.is_passive)
        if goal_of[ids[i]] is not None
    }
    if allocation.launch != expected_launch:
        found.append(f"hp: launch must be {expected_launch}, got {allocation.launch}")
    for ugv in expected_launch.values():
        transitions[ugv] += 1
    for ugv, count in transitions.items():
        if count > 1:
            found.append(f"transitions: UGV {ugv} helps {count} MAVs change state (at most 1)")
    return found
