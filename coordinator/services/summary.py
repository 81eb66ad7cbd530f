"""The summary of an exploration run (summary.json): floor coverage against a known map, timings,
teams and messages dropped."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import numpy.typing as npt

from coordinator.services.exploration import RunResult
from gridmap.occupancy import OccupancyMap, reachable_free
from protocol.grid import FREE, OCCUPIED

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


def elevated_coverage(result: RunResult, surface: npt.NDArray[np.bool_]) -> float:
    """Mapped share (elevated value SURFACE) of the elevated cells ``surface`` marks (the
    truth's reachable surfaces); 1.0 when there is nothing to map."""
    total = int(np.count_nonzero(surface))
    if total == 0:
        return 1.0
    if result.elevated_cells is None:
        return 0.0
    return int(np.count_nonzero((result.elevated_cells == OCCUPIED) & surface)) / total


def build_summary(
    result: RunResult,
    truth: OccupancyMap | None,
    *,
    world: str,
    seed: int | None,
    allocator: str,
    surface: npt.NDArray[np.bool_] | None = None,
) -> dict[str, Any]:
    """The summary.json document (field names are part of the interface).

    ``truth`` is the map coverage is measured against (the simulator's ground truth, or a
    deployed coordinator's prior map); without one, ``coverage.floor`` is null. ``surface``
    marks the elevated cells to map (Dewan et al. 2013's area A; disjoint from the floor F);
    ``coverage.elevated`` is null without it, and ``coverage.total`` is the mapped share of
    F and A together.
    """
    floor = None if truth is None else floor_coverage(result, truth)
    elevated = None if surface is None else elevated_coverage(result, surface)
    total: float | None = None
    if truth is not None and surface is not None and floor is not None and elevated is not None:
        starts = [r.start_xy for r in result.agents.values() if r.start_xy is not None]
        floor_cells = FloorCoverage(truth, starts).total
        surface_cells = int(np.count_nonzero(surface))
        both = floor_cells + surface_cells
        total = (floor * floor_cells + elevated * surface_cells) / both if both else 1.0
    agents = [
        {
            "id": r.agent_id,
            "kind": r.kind,
            "distance_m": round(r.distance_m, 6),
            "start_xy": None if r.start_xy is None else [round(v, 6) for v in r.start_xy],
            "team": result.team_of.get(r.agent_id),
        }
        for r in result.agents.values()
    ]
    return {
        "world": world,
        "seed": seed,
        "allocator": allocator,
        "completed": result.completed,
        "stopped": result.stopped,
        "goals_left": result.goals_left,
        "iterations": result.iterations,
        "total_distance_m": round(sum(r.distance_m for r in result.agents.values()), 6),
        "agents": agents,
        "coverage": {"floor": floor, "elevated": elevated, "total": total},
        "planning_cell_m": result.planning_cell_m,
        "mission_time_s": round(result.mission_times_s[-1], 6) if result.mission_times_s else None,
        "coverage_over_time": (
            None if truth is None or not result.newly_free else coverage_over_time(result, truth)
        ),
        "iteration_time_s": _stats(result.iteration_times_s),
        # The allocator alone (the IP's model build + solve); planning_time_s is the whole
        # of the coordinator's planning (frontiers, costs, utilities, allocation).
        "allocation_time_s": _stats(
            [b + s for b, s in zip(result.build_times_s, result.solve_times_s, strict=False)]
        ),
        "ip_build_time_s": _stats(result.build_times_s),
        "ip_solve_time_s": _stats(result.solve_times_s),
        "planning_time_s": _stats(result.allocation_times_s),
        "wall_time_s": result.wall_time_s,
        "rejected_messages": dict(result.rejected),
        "teams": team_summary(result),
        "messages_dropped": result.messages_dropped,
    }


def team_summary(result: RunResult) -> dict[str, Any]:
    """``teams`` of summary.json: the team count of each iteration and the last teams.

    One count per iteration carried out; ``final`` is the last teams formed (the plan that
    ended the run forms them too). A centralized run (``teams off``) has one team every
    iteration and no membership.
    """
    if not result.teams:
        return {"count_per_iteration": [1] * result.iterations, "final": None}
    last = result.teams[-1]
    return {
        "count_per_iteration": [
            int(str(t["k"])) for t in result.teams if int(str(t["iteration"])) < result.iterations
        ],
        "final": {"teams": last["teams"], "leaders": last["leaders"]},
    }
