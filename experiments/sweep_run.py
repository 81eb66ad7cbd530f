"""What measuring one sweep run shares: its warnings, its exploration, its medians and words.

Each experiment's ``run_one`` (:mod:`experiments.allocation_run`, :mod:`experiments.teams_run`)
runs one exploration in its process with these and turns it into that experiment's rows.
"""

from __future__ import annotations

import logging
import statistics
import traceback
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from coordinator.services.run_result import IterationInfo, RunResult
from sims.explore import ExploreRun, scenario_truth
from sims.fleet import run_in_process
from sims.scenario import ExploreScenario

__all__ = ["WarningCounter", "counting_warnings", "describe", "explore", "median", "stopped"]


class WarningCounter(logging.Handler):
    """Counts WARNING-or-worse records and keeps the first message (``logger: message``)."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.count = 0
        self.first = ""

    def emit(self, record: logging.LogRecord) -> None:
        self.count += 1
        if not self.first:
            self.first = f"{record.name}: {record.getMessage()}"


@contextmanager
def counting_warnings() -> Iterator[WarningCounter]:
    """A :class:`WarningCounter` on the root logger while the block runs."""
    counter = WarningCounter()
    root = logging.getLogger()
    root.addHandler(counter)
    try:
        yield counter
    finally:
        root.removeHandler(counter)


def explore(scenario: ExploreScenario) -> tuple[ExploreRun, list[IterationInfo]]:
    """Run in this process, keeping each iteration's progress, measured as
    sims.explore.explore measures (:func:`sims.explore.scenario_truth`)."""
    truth, surface = scenario_truth(scenario)
    infos: list[IterationInfo] = []
    result = run_in_process(scenario, progress=infos.append)
    return ExploreRun(scenario=scenario, result=result, truth=truth, surface=surface), infos


def median(values: Sequence[float]) -> float:
    """The median, 0 for none (as summary.json's statistics)."""
    return float(statistics.median(values)) if values else 0.0


def describe(exc: BaseException) -> str:
    """``Type: message (at file:line in function)`` of the innermost frame that raised."""
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno} in {frames[-1].name})"
    return f"{type(exc).__name__}: {exc}{where if frames else ''}"


def stopped(result: RunResult) -> str:
    """Why a run ended, as summary.json says it: ``""`` (completed) or the coordinator's word
    (``RunResult.stopped``: ``"max_iterations"``, ``"unallottable"``, ``"no_agents"``,
    ``"no_mavs"``, ...); ``"ended"`` for a result that does not say."""
    if result.completed:
        return ""
    return result.stopped or "ended"
