"""One run of the allocation experiment: explore in this process and measure it as rows.

A variant allocator (:data:`experiments.allocation_config.VARIANTS`) is entered in the
registry for the duration of one run, in the process that runs it.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Iterator
from contextlib import contextmanager

from coordinator.allocation import ALLOCATORS
from experiments.allocation_config import VARIANTS, RunSpec
from experiments.allocation_rows import IterationRow, RunOutcome, RunRow, Setting
from experiments.sweep_rows import setting_columns
from experiments.sweep_run import counting_warnings, describe, explore, median, stopped

__all__ = ["run_one"]

log = logging.getLogger(__name__)


@contextmanager
def _registered(name: str) -> Iterator[None]:
    """Enter a :data:`VARIANTS` allocator in the registry for one run (the fleet builds its
    allocator by name); the registry's own names are left alone."""
    if name in ALLOCATORS or name not in VARIANTS:
        yield
        return
    ALLOCATORS[name] = VARIANTS[name]
    try:
        yield
    finally:
        del ALLOCATORS[name]


def _setting(spec: RunSpec) -> Setting:
    """The columns naming the run's setting (agents: UGVs + MAVs)."""
    return Setting(**setting_columns(spec), allocator=spec.allocator, seed=spec.seed)


def _failed(spec: RunSpec, error: str, warnings: int) -> RunRow:
    return RunRow(
        **_setting(spec),
        completed=False,
        iterations=0,
        total_distance_m=0.0,
        distance_per_agent_m=0.0,
        ugv_distance_m=0.0,
        mav_distance_m=0.0,
        agent_distances_m="",
        coverage_floor=None,
        coverage_elevated=None,
        coverage_total=None,
        iteration_time_median_s=0.0,
        planning_time_median_s=0.0,
        allocation_time_median_s=0.0,
        ip_build_time_median_s=0.0,
        ip_solve_time_median_s=0.0,
        wall_time_s=0.0,
        warnings=warnings,
        stopped="error",
        error=error,
    )


def run_one(spec: RunSpec) -> RunOutcome:
    """Run one exploration (in this process) and measure it; a failed run is a row with
    ``error`` set, so one bad run does not end a sweep."""
    with counting_warnings() as counter:
        try:
            with _registered(spec.allocator):
                run, infos = explore(spec.scenario())
        except Exception as exc:  # any failure of one run is that run's result
            # A sweep is hours of runs: a run that fails (a bad world, a fleet that did not
            # start, or a bug the run uncovers) becomes a row saying what failed where, and
            # the sweep goes on; the caller's report lists failed rows.
            failed = dataclasses.replace(
                _failed(spec, describe(exc), counter.count), first_warning=counter.first
            )
            log.warning("%s: run failed", spec, exc_info=True)
            return RunOutcome(row=failed, iterations=())
    res = run.result
    agents = sorted(res.agents.values(), key=lambda r: r.agent_id)
    summary = run.summary()
    coverage = summary["coverage"]
    alloc = [b + s for b, s in zip(res.build_times_s, res.solve_times_s, strict=False)]
    total = sum(r.distance_m for r in agents)
    setting = _setting(spec)
    row = RunRow(
        **setting,
        completed=res.completed,
        iterations=res.iterations,
        total_distance_m=round(total, 6),
        distance_per_agent_m=round(total / setting["agents"], 6),
        ugv_distance_m=round(float(sum(r.distance_m for r in agents if r.kind != "mav")), 6),
        mav_distance_m=round(float(sum(r.distance_m for r in agents if r.kind == "mav")), 6),
        agent_distances_m=";".join(f"{r.agent_id}={r.distance_m:.3f}" for r in agents),
        coverage_floor=coverage["floor"],
        coverage_elevated=coverage["elevated"],
        coverage_total=coverage["total"],
        iteration_time_median_s=median(res.iteration_times_s),
        planning_time_median_s=median(res.allocation_times_s),
        allocation_time_median_s=median(alloc),
        ip_build_time_median_s=median(res.build_times_s),
        ip_solve_time_median_s=median(res.solve_times_s),
        wall_time_s=res.wall_time_s,
        warnings=counter.count,
        stopped=stopped(res),
        first_warning=counter.first,
    )
    # The planner runs once more than ``progress`` is called (the last plan finds nothing
    # left, or nothing allottable): entry k of the time lists is iteration k's plan.
    its = tuple(
        IterationRow(
            **setting,
            iteration=info.iteration,
            frontiers=info.frontiers,
            allocation_time_s=alloc[k],
            ip_build_time_s=res.build_times_s[k],
            ip_solve_time_s=res.solve_times_s[k],
            planning_time_s=res.allocation_times_s[k],
            iteration_time_s=res.iteration_times_s[k],
        )
        for k, info in enumerate(infos)
        if k < min(len(alloc), len(res.iteration_times_s))
    )
    return RunOutcome(row=row, iterations=its)
