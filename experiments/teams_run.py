"""One run of the team-mode experiment: explore in this process and measure it as rows."""

from __future__ import annotations

import logging
import statistics

from coordinator.services.run_result import RunResult
from coordinator.teams import TeamFormationConfig
from experiments.sweep_rows import setting_columns
from experiments.sweep_run import (
    WarningCounter,
    counting_warnings,
    describe,
    explore,
    median,
    stopped,
)
from experiments.teams_config import RunSpec
from experiments.teams_rows import IterationRow, RunOutcome, RunRow, Setting
from sims.comm import CommSpec

__all__ = ["run_one", "team_counts"]

log = logging.getLogger(__name__)


def _setting(spec: RunSpec) -> Setting:
    return Setting(
        **setting_columns(spec),
        mode=spec.mode,
        teams=spec.teams,
        comm=spec.comm,
        team_split_m=_split_m(spec),
        seed=spec.seed,
    )


def _split_m(spec: RunSpec) -> float:
    """The split distance ``auto`` uses in this run (the scenario's rule for None)."""
    if spec.team_split_m is not None:
        return spec.team_split_m
    range_m = CommSpec.parse(spec.comm).range_m
    return range_m if range_m is not None else TeamFormationConfig().split_distance_m


def _failed(spec: RunSpec, error: str, counter: WarningCounter) -> RunRow:
    return RunRow(
        **_setting(spec),
        completed=False,
        iterations=0,
        total_distance_m=0.0,
        distance_per_agent_m=0.0,
        coverage_floor=None,
        coverage_elevated=None,
        allocation_time_median_s=0.0,
        planning_time_median_s=0.0,
        iteration_time_median_s=0.0,
        team_count_max=0,
        team_count_mean=0.0,
        teams_final=0,
        messages_dropped=0,
        wall_time_s=0.0,
        warnings=counter.count,
        stopped="error",
        error=error,
        first_warning=counter.first,
    )


def team_counts(result: RunResult) -> list[int]:
    """The number of teams in each iteration carried out (1 each when planned centrally).

    An iteration without a team record (none is expected) keeps the previous count.
    """
    by_iteration: dict[int, int] = {}
    for entry in result.teams:
        it, k = entry.get("iteration"), entry.get("k")
        if isinstance(it, int) and isinstance(k, int):
            by_iteration[it] = k
    counts: list[int] = []
    last = 1
    for it in range(result.first_iteration, result.iterations):
        last = by_iteration.get(it, last)
        counts.append(last)
    return counts


def run_one(spec: RunSpec) -> RunOutcome:
    """Run one exploration (in this process) and measure it; a failed run is a row with
    ``error`` set, so one bad run does not end a sweep."""
    with counting_warnings() as counter:
        try:
            run, infos = explore(spec.scenario())
        except Exception as exc:  # one failed run is that run's row; the sweep goes on
            log.warning("%s: run failed", spec, exc_info=True)
            return RunOutcome(row=_failed(spec, describe(exc), counter), iterations=())
    result = run.result
    coverage = run.summary()["coverage"]
    alloc = [b + s for b, s in zip(result.build_times_s, result.solve_times_s, strict=False)]
    total = float(sum(a.distance_m for a in result.agents.values()))
    counts = team_counts(result)
    setting = _setting(spec)
    dropped = result.messages_dropped or {}
    row = RunRow(
        **setting,
        completed=result.completed,
        iterations=result.iterations,
        total_distance_m=round(total, 6),
        distance_per_agent_m=round(total / setting["agents"], 6),
        coverage_floor=coverage["floor"],
        coverage_elevated=coverage["elevated"],
        allocation_time_median_s=median(alloc),
        planning_time_median_s=median(result.allocation_times_s),
        iteration_time_median_s=median(result.iteration_times_s),
        team_count_max=max(counts, default=1),
        team_count_mean=round(statistics.fmean(counts), 6) if counts else 1.0,
        teams_final=counts[-1] if counts else 1,
        messages_dropped=int(dropped.get("total", 0)),
        wall_time_s=result.wall_time_s,
        warnings=counter.count,
        stopped=stopped(result),
        first_warning=counter.first,
    )
    # Entry k of the time lists is iteration k's plan (the planner runs once more than
    # ``progress`` is called: the last plan finds nothing left).
    n = min(len(infos), len(alloc), len(result.iteration_times_s), len(counts))
    its = tuple(
        IterationRow(
            **setting,
            iteration=infos[k].iteration,
            team_count=counts[k],
            frontiers=infos[k].frontiers,
            allocation_time_s=alloc[k],
            planning_time_s=result.allocation_times_s[k],
            iteration_time_s=result.iteration_times_s[k],
        )
        for k in range(n)
    )
    return RunOutcome(row=row, iterations=its)
