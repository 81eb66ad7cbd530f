"""The allocation experiment's results: one row per run, one per iteration, as CSV rows."""

from __future__ import annotations

from dataclasses import dataclass

from experiments.sweep_rows import Outcome, SettingColumns, SettingRow

__all__ = ["IterationRow", "RunOutcome", "RunRow", "Setting"]


class Setting(SettingColumns):
    """The columns that name a run's setting, first in every row of the experiment."""

    allocator: str
    seed: int


@dataclass(frozen=True, slots=True, kw_only=True)
class _SettingRow(SettingRow):
    """The fields of :class:`Setting`, first in every row."""

    allocator: str
    seed: int


@dataclass(frozen=True, slots=True, kw_only=True)
class RunRow(_SettingRow):
    """One run: the CSV row (times are the medians over the run's iterations).

    ``agent_distances_m`` is ``id=metres`` per agent, ``;``-separated. ``stopped`` is why a
    run that is not ``completed`` ended, summary.json's word (``"max_iterations"``,
    ``"unallottable"``: goals left that no allotment could take, ``"no_agents"``,
    ``"no_mavs"``), or ``"error"`` (the run failed: the numbers are zeros and ``error`` says
    why). ``warnings`` counts the WARNING records
    logged during the run and ``first_warning`` is the first (logger: message).
    """

    completed: bool
    iterations: int
    total_distance_m: float
    distance_per_agent_m: float
    ugv_distance_m: float
    mav_distance_m: float
    agent_distances_m: str
    coverage_floor: float | None
    coverage_elevated: float | None
    coverage_total: float | None
    iteration_time_median_s: float
    planning_time_median_s: float
    allocation_time_median_s: float
    ip_build_time_median_s: float
    ip_solve_time_median_s: float
    wall_time_s: float
    warnings: int
    stopped: str
    error: str = ""
    first_warning: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class IterationRow(_SettingRow):
    """One iteration of one run: Fig. 4(g)'s time against the number of frontiers.

    ``frontiers`` is the number of floor frontiers (clusters of frontier cells) the
    coordinator saw in that iteration; the allocator's times are its model build and solve.
    """

    iteration: int
    frontiers: int
    allocation_time_s: float
    ip_build_time_s: float
    ip_solve_time_s: float
    planning_time_s: float
    iteration_time_s: float


@dataclass(frozen=True, slots=True, kw_only=True)
class RunOutcome(Outcome[RunRow, IterationRow]):
    """What a worker sends back for one run."""
