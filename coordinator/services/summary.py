"""The summary of an exploration run (summary.json): floor coverage against a known map, timings."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import numpy.typing as npt

from coordinator.services.exploration import RunResult
from gridmap.occupancy import OccupancyMap, reachable_free
from protocol.grid import FREE

__all__ = ["FloorCoverage", "build_summary", "coverage_over_time", "floor_coverage"]


class FloorCoverage:
    """Known free floor / free floor reachable (8-connected) from the start points.

    The one coverage formula of tandem: the progress bar, summary.json and the tests use it.
    """

    def __init__(self, truth: OccupancyMap, starts_xy: Iterable[tuple[float, float]]) -> None:
        cells = [truth.geometry.world_to_cell(x, y) for x, y in starts_xy]
        self.reachable = reachable_free(truth, cells)
        self.total = int(self.reachable.sum())

    def of(self, cells: npt.NDArray[np.int8]) -> float:
        """The covered fraction in [0, 1] of a (height, width) map (0 when nothing is reachable)."""
        if self.total == 0:
            return 0.0
        known = int(np.count_nonzero((cells == FREE) & self.reachable))
        return known / self.total


def coverage_over_time(result: RunResult, truth: OccupancyMap) -> list[dict[str, float | int]]:
    """Floor coverage and simulated mission time after each iteration of the run.

    Entry 0 is the map of the agents' start scans. Cells counted are those that became FREE
    in the fused map and are free floor reachable in ``truth`` (a simulated laser never
    marks such a cell occupied, so the last entry equals ``coverage.floor``).
    """
    starts = [r.start_xy for r in result.agents.values() if r.start_xy is not None]
    meter = FloorCoverage(truth, starts)
    known = np.zeros(meter.reachable.size, dtype=bool)
    rows: list[dict[str, float | int]] = []
    for j, (cells, mission_s) in enumerate(
        zip(result.newly_free, result.mission_times_s, strict=True)
    ):
        known[cells] = True
        covered = int(np.count_nonzero(known & meter.reachable.ravel()))
        rows.append(
            {
                "iteration": result.first_iteration + j,
                "mission_time_s": round(mission_s, 6),
                "floor": covered / meter.total if meter.total else 0.0,
            }
        )
    return rows


def floor_coverage(result: RunResult, truth: OccupancyMap) -> float:
    """The floor coverage of a run's final map, from the starts its agents reported."""
    starts = [r.start_xy for r in result.agents.values() if r.start_xy is not None]
    return FloorCoverage(truth, starts).of(result.cells)


def _stats(values: list[float]) -> dict[str, float]:
    if not values:
        return {"median": 0.0, "p95": 0.0, "max": 0.0}
    arr = np.asarray(values)
    return {
        "median": float(np.median(arr)),
        "p95": float(np.percentile(arr, 95)),
        "max": float(arr.max()),
    }


def build_summary(
    result: RunResult,
    truth: OccupancyMap | None,
    *,
    world: str,
    seed: int | None,
    allocator: str,
) -> dict[str, Any]:
    """The summary.json document (field names are part of the interface).

    ``truth`` is the map coverage is measured against (the simulator's ground truth, or a
    deployed coordinator's prior map); without one, ``coverage.floor`` is null.
    """
    agents = [
        {"id": r.agent_id, "kind": r.kind, "distance_m": round(r.distance_m, 6)}
        for r in result.agents.values()
    ]
    return {
        "world": world,
        "seed": seed,
        "allocator": allocator,
        "completed": result.completed,
        "iterations": result.iterations,
        "total_distance_m": round(sum(r.distance_m for r in result.agents.values()), 6),
        "agents": agents,
        "coverage": {"floor": None if truth is None else floor_coverage(result, truth)},
        "planning_cell_m": result.planning_cell_m,
        "mission_time_s": round(result.mission_times_s[-1], 6) if result.mission_times_s else None,
        "coverage_over_time": (
            None if truth is None or not result.newly_free else coverage_over_time(result, truth)
        ),
        "iteration_time_s": _stats(result.iteration_times_s),
        "allocation_time_s": _stats(result.allocation_times_s),
        "wall_time_s": result.wall_time_s,
        "rejected_messages": dict(result.rejected),
    }
