"""The team-mode experiment's results: one row per run, one per iteration, as CSV rows."""

from __future__ import annotations

from dataclasses import dataclass

from experiments.sweep_rows import Outcome, SettingColumns, SettingRow

__all__ = ["IterationRow", "RunOutcome", "RunRow", "Setting"]


class Setting(SettingColumns):
    """The columns that name a run's setting, first in every row of the experiment."""

    mode: str
    teams: str
    comm: str
    team_split_m: float
    seed: int


@dataclass(frozen=True, slots=True, kw_only=True)
class _SettingRow(SettingRow):
    """The fields of :class:`Setting`, first in every row."""

    mode: str
    teams: str
    comm: str
    team_split_m: float
    seed: int


@dataclass(frozen=True, slots=True, kw_only=True)
class RunRow(_SettingRow):
    """One run: the CSV row (times are medians over the run's iterations).

    ``allocation_time_median_s`` is the allocator's model build plus solve per iteration,
    summed over the teams (as one host running the teams' IPs one after the other);
    ``planning_time_median_s`` is the coordinator's whole planning step (team formation,
    frontiers, costs and every team's IP). ``team_count_max`` and ``team_count_mean`` are
    over the iterations (1 for ``centralized``), ``teams_final`` the last iteration's
    count. ``messages_dropped`` is what the comm model dropped (0 on an ideal network).
    ``stopped`` is why a run that is not ``completed`` ended, summary.json's word
    (``"max_iterations"``, ``"unallottable"``, ``"no_agents"``, ``"no_mavs"``), or
    ``"error"`` (the numbers are zeros and ``error`` says why); ``warnings`` counts the
    WARNING records logged during the run.
    """

    completed: bool
    iterations: int
    total_distance_m: float
    distance_per_agent_m: float
    coverage_floor: float | None
    coverage_elevated: float | None
    allocation_time_median_s: float
    planning_time_median_s: float
    iteration_time_median_s: float
    team_count_max: int
    team_count_mean: float
    teams_final: int
    messages_dropped: int
    wall_time_s: float
    warnings: int
    stopped: str
    error: str = ""
    first_warning: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class IterationRow(_SettingRow):
    """One iteration of one run: its teams, frontiers and times (Fig. 5(b) per iteration)."""

    iteration: int
    team_count: int
    frontiers: int
    allocation_time_s: float
    planning_time_s: float
    iteration_time_s: float


@dataclass(frozen=True, slots=True, kw_only=True)
class RunOutcome(Outcome[RunRow, IterationRow]):
    """What a worker sends back for one run."""
