"""The allocation problem of Dewan et al. 2013 §III-C as plain data.

One :class:`AllocationProblem` carries everything an allocator needs: agents (UGVs and MAVs,
each MAV passive or active and the UGV it follows), candidate goals of three kinds, the
utility ``V(j)`` of every goal, the path cost ``D(i, j)`` of every agent to every goal, the
visibility pairs of Eq. 7 (FF and CF), the minimum distance ``C`` between allotted goals and
the cost of an active MAV rejoining a UGV (the ``ha`` term of Eq. 6). It checks its own
consistency when built.

What it means lives next to it: :mod:`coordinator.allocation_terms` turns it into the
coefficients of Eq. 6 and the index sets of Eq. 7–8 that every allocator shares, and
:mod:`coordinator.allocation_outcome` holds the :class:`~coordinator.allocation_outcome.Allocation`
an allocator returns, its objective and its constraint check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from coordinator.errors import CoordinatorError
from protocol.messages.fleet import AGENT_KINDS

__all__ = [
    "GOAL_KINDS",
    "MAV_STATES",
    "AllocationError",
    "AllocationProblem",
    "Goal",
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
