"""One exploration run as a library call: scenario in, result and summary out.

The command ``tandem-sim explore`` and the experiments call :func:`explore`; it runs the
scenario in one process (a router session and the agents' client sessions on threads) or as
one OS process per vehicle, and measures coverage against the world's ground truth: the
floor F the UGVs can reach and, in a world with an elevated layer, the surfaces A above it
(Dewan et al. 2013 §III-A).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from coordinator.services.exploration import IterationInfo, RunResult
from coordinator.services.summary import FloorCoverage, build_summary
from gridmap.occupancy import OccupancyMap
from sims.errors import SimError
from sims.fleet import run_in_process, run_processes
from sims.scenario import ExploreScenario, scenario_world
from sims.starts import resolve_starts

__all__ = ["ExploreRun", "Progress", "explore", "scenario_truth"]

#: Called after every iteration with (floor coverage in [0, 1], iterations done).
Progress = Callable[[float, int], None]


@dataclass(frozen=True, slots=True, kw_only=True)
class ExploreRun:
    """A finished (or stopped) exploration with the ground truth it is measured against."""

    scenario: ExploreScenario
    result: RunResult
    truth: OccupancyMap
    #: The elevated cells to map (reachable surfaces of the world); None without any.
    surface: npt.NDArray[np.bool_] | None = None

    def summary(self) -> dict[str, Any]:
        """The summary.json document."""
        return build_summary(
            self.result,
            self.truth,
            world=self.scenario.world,
            seed=self.scenario.seed,
            allocator=self.scenario.allocator,
            surface=self.surface,
        )


def scenario_truth(
    scenario: ExploreScenario,
) -> tuple[OccupancyMap, npt.NDArray[np.bool_] | None]:
    """What a run of ``scenario`` is measured against: the UGVs' floor (desks occupied) and
    the reachable desk tops (None in a world without them).

    Raises:
        SimError: the MAVs would not fly above every desk, or the world is invalid.
    """
    world = scenario_world(scenario)
    if scenario.mavs and world.regions:
        tallest = max(region.height_m for region in world.regions)
        if scenario.mav_altitude_m <= tallest:
            raise SimError(
                f"mav_altitude_m {scenario.mav_altitude_m} is not above the tallest elevated "
                f"region of {world.name} ({tallest:.2f} m): the MAVs must fly higher"
            )
    truth = world.ugv_occupancy()
    surface = world.reachable_surface(resolve_starts(scenario, truth)) if world.regions else None
    return truth, surface


def explore(
    scenario: ExploreScenario,
    *,
    processes: bool = False,
    progress: Progress | None = None,
    stop: threading.Event | None = None,
) -> ExploreRun:
    """Run ``scenario``; ``progress`` sees each iteration of an in-process run.

    Setting ``stop`` ends the run early; the result then holds what was mapped so far.

    Raises:
        SimError: the world or the scenario is invalid, or the fleet failed.
        GridMapError: the map cannot be read.
    """
    truth, surface = scenario_truth(scenario)
    if processes:
        result = run_processes(scenario, stop=stop)
        return ExploreRun(scenario=scenario, result=result, truth=truth, surface=surface)
    on_iteration: Callable[[IterationInfo], None] | None = None
    if progress is not None:
        meter = FloorCoverage(truth, resolve_starts(scenario, truth))
        report = progress

        def on_iteration(info: IterationInfo) -> None:
            if info.cells is not None:
                report(meter.of(info.cells), info.iteration + 1)

    result = run_in_process(scenario, progress=on_iteration, stop=stop)
    return ExploreRun(scenario=scenario, result=result, truth=truth, surface=surface)
