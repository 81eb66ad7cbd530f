"""What an exploration run reports: per-iteration progress and the run's result."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from coordinator.services.admission import AgentRecord
from protocol.grid import GridGeometry
from protocol.messages import RunOutcome

__all__ = ["Ending", "IterationInfo", "RunResult"]


@dataclass(frozen=True, slots=True)
class Ending:
    """How a run ended: the outcome and reason its agents are told (``CoordStatus``), and
    ``stopped``, the summary's word for why a run that did not complete ended (None when it
    completed or has not ended)."""

    outcome: RunOutcome = ""
    stopped: str | None = None
    reason: str = ""

    @classmethod
    def completed(cls) -> Ending:
        return cls("completed")

    @classmethod
    def capped(cls, max_iterations: int) -> Ending:
        return cls("stopped", "max_iterations", f"max_iterations ({max_iterations}) reached")

    @classmethod
    def signal(cls) -> Ending:
        return cls("stopped", "signal", "signal")

    @classmethod
    def unallottable(cls, goals_left: int) -> Ending:
        """Reachable goals no allotment can take (a MAV goal no UGV can watch, Eq. 7)."""
        return cls("stopped", "unallottable", f"{goals_left} goals left that no allotment can take")

    @classmethod
    def no_agents(cls) -> Ending:
        return cls("failed", "no_agents", "no live agent came back in time")

    @classmethod
    def no_mavs(cls, elevated_goals: int) -> Ending:
        """The floor is done; the elevated layer is not, and no MAV came back."""
        return cls("failed", "no_mavs", f"no MAV came back for {elevated_goals} elevated goals")

    @classmethod
    def error(cls, exc: Exception) -> Ending:
        return cls("failed", "error", str(exc)[:1000])


@dataclass(frozen=True, slots=True, kw_only=True)
class IterationInfo:
    """Progress of the run after one iteration."""

    iteration: int
    known_cells: int
    frontiers: int
    live_agents: int
    cells: npt.NDArray[np.int8] | None = None


@dataclass(slots=True, kw_only=True)
class RunResult:
    """Everything a run produced.

    The time series have one entry per map state of this coordinator's run: entry ``j`` is
    the fused map after ``j`` of its iterations (``j = 0``: the agents' start scans, before
    the first), so they hold one entry more than ``iteration_times_s``. ``newly_free[j]``
    holds the flat cell indices that became FREE in entry ``j`` (entry 0: every FREE
    cell), so the FREE cells after ``j`` iterations are the union of the first ``j + 1``;
    ``mission_times_s[j]`` is the simulated mission time then: per iteration the longest
    drive of a reporting agent (its report's vehicle stamp minus its previous one),
    cumulated. ``first_iteration`` is the iteration number this coordinator started at
    (not 0 when it continued a run after a restart); ``iterations`` counts from the run's
    start. The series are empty in a result that did not record them (an older file).
    """

    completed: bool
    iterations: int
    agents: dict[str, AgentRecord]
    cells: npt.NDArray[np.int8]
    geometry: GridGeometry
    iteration_times_s: list[float]
    allocation_times_s: list[float]
    rejected: Counter[str]
    wall_time_s: float
    frontier_cells: npt.NDArray[np.int64]
    mission_times_s: list[float] = field(default_factory=list)
    newly_free: list[npt.NDArray[np.uint32]] = field(default_factory=list)
    first_iteration: int = 0
    #: Cell size (m) the planner costed paths on (0: not recorded).
    planning_cell_m: float = 0.0
    #: The fused elevated layer (-1 unknown, 0 no surface, 50 detected, 100 mapped), or None
    #: in a result that did not record it.
    elevated_cells: npt.NDArray[np.int8] | None = None
    #: The allocator's model build and solve time per iteration (the IP's; 0 for a greedy).
    #: Reachable goals no allotment could take when the run ended (a MAV goal no UGV can
    #: watch, Eq. 7); such a run is not ``completed``.
    goals_left: int = 0
    build_times_s: list[float] = field(default_factory=list)
    solve_times_s: list[float] = field(default_factory=list)
    #: Team mode (Dewan et al. 2013 §IV): each iteration's teams (``TeamAssignment.to_dict``
    #: with the iteration and each team's leader), and the last teams' agent -> team id;
    #: empty when the run planned centrally.
    teams: list[dict[str, object]] = field(default_factory=list)
    team_of: dict[str, int] = field(default_factory=dict)
    #: Messages the communication model dropped (None: no model, an ideal network).
    messages_dropped: dict[str, Any] | None = None
    #: Why a run that did not complete ended (:attr:`Ending.stopped`; None: it completed, or
    #: a result file that did not record it).
    stopped: str | None = None
