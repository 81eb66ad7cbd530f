"""Where a scenario's vehicles start: seeded open cells packed together, MAVs on their UGVs."""

from __future__ import annotations

import math

import numpy as np

from gridmap.occupancy import OccupancyMap
from gridmap.planning import traversable
from sims.fleet_errors import FleetError
from sims.scenario import ExploreScenario

__all__ = ["agent_starts", "choose_starts", "resolve_starts"]


def choose_starts(
    truth: OccupancyMap, count: int, *, radius_m: float, rng: np.random.Generator
) -> list[tuple[float, float]]:
    """Start points: a random open cell, then the others packed around it ~0.6 m apart.

    Only cells at least 2 robot radii from walls are used, so every robot can move.
    """
    open_cells = traversable(np.asarray(truth.cells), truth.geometry, 2 * radius_m)
    candidates = np.argwhere(open_cells)  # (iy, ix)
    if candidates.shape[0] == 0:
        raise FleetError("the world has no free cell far enough from walls to start on")
    geo = truth.geometry
    first = candidates[rng.integers(candidates.shape[0])]
    centre = np.array(geo.cell_to_world(int(first[1]), int(first[0])))
    xy = (
        geo.origin_x_m + (candidates[:, 1] + 0.5) * geo.resolution_m,
        geo.origin_y_m + (candidates[:, 0] + 0.5) * geo.resolution_m,
    )
    points = np.stack(xy, axis=1)
    order = np.argsort(np.linalg.norm(points - centre, axis=1), kind="stable")
    chosen: list[tuple[float, float]] = []
    for i in order:
        p = (float(points[i, 0]), float(points[i, 1]))
        if all(math.dist(p, q) >= 0.6 for q in chosen):
            chosen.append(p)
            if len(chosen) == count:
                return chosen
    raise FleetError(f"no room for {count} robots around the start point")


def resolve_starts(scenario: ExploreScenario, truth: OccupancyMap) -> list[tuple[float, float]]:
    """The scenario's starts, or seeded ones."""
    if scenario.starts:
        for x, y in scenario.starts:
            if not truth.is_free(x, y):
                raise FleetError(f"start ({x}, {y}) is not on a free cell")
        return list(scenario.starts)
    rng = np.random.default_rng(scenario.seed)
    return choose_starts(truth, scenario.ugvs, radius_m=scenario.robot_radius_m, rng=rng)


def agent_starts(scenario: ExploreScenario, truth: OccupancyMap) -> dict[str, tuple[float, float]]:
    """Every vehicle's start, UGVs then MAVs: a MAV starts where the UGV it follows does
    (``truth`` is the UGVs' floor, :func:`scenario_world` (...).ugv_occupancy())."""
    starts = dict(zip(scenario.ugv_ids, resolve_starts(scenario, truth), strict=True))
    for mav, ugv in scenario.mav_pairs.items():
        starts[mav] = starts[ugv]
    return starts
