"""One UGV+MAV exploration iteration (Dewan et al. 2013 §III): goals of both layers, one program.

The floor side is the existing iteration planner (:mod:`coordinator.exploration`): floor
frontiers, their goals and the UGVs' path costs. This module adds, per §III:

* **MAV frontiers** from the fused elevated layer (values of
  :data:`protocol.messages.DETECTED`): connected groups of cells a sonar found elevated that
  no depth reading has mapped. A group that touches a mapped surface cell is the unmapped
  contour of a blob being mapped: an *active* MAV frontier; a group that touches none is a
  detected but unmapped region: a *passive* MAV frontier (§III-B). Groups are sampled into
  goals every ``goal_spacing_m``, at most ``max_mav_goals`` in all (the paper bounds the
  candidates by clustering; the bound is the parameter).
* **Utility** V(j) (§III-C): for a floor goal, the unknown floor cells the UGV's laser would
  cross from there (rays cast to its range through what is not known to be occupied,
  ``utility_rays`` rays, each sample one cell); for a MAV goal, the detected-unmapped cells
  under the depth sensor's footprint.
* **Air costs** D(i, j) for MAVs: shortest paths on the *air map* (the floor map with every
  cell of the elevated layer >= DETECTED made free: MAVs fly above desks; walls block them).
* **Visibility** for Eq. 7: line of sight through walls (floor cells occupied and not
  elevated) within ``sight_range_m``, from UGV goals and UGV positions to MAV goals.

Everything goes to one :class:`~coordinator.allocation.AllocationProblem` and one allocator
call; the plan's routes give each robot's path from the distance fields already computed
(floor fields for UGVs, air fields for MAVs).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from coordinator.allocation import Allocation, AllocationProblem, Allocator, Goal
from coordinator.errors import CoordinatorError
from coordinator.exploration import (
    CellPath,
    ExplorationConfig,
    IterationPlan,
    IterationPlanner,
    RobotState,
    make_planner,
)
from coordinator.visibility import visibility_pairs
from gridmap.coarse_planner import CoarsePlanner
from gridmap.distance import DistanceFields
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from protocol.messages import DETECTED

__all__ = ["TeamConfig", "TeamPlanner", "air_map", "floor_utility", "mav_frontier_goals"]

SURFACE = 100
#: Distance between the samples of a utility ray.
UTILITY_STEP_M = 0.1
#: Frontier ids of pocket goals start here (:func:`pocket_goals`); their utility is the
#: pocket's size, since none of its cells is a known surface yet.
POCKET_ID = 2_000_000
#: The goal utilities :class:`TeamConfig` offers.
UTILITIES = ("cells", "uniform")


@dataclass(frozen=True, slots=True, kw_only=True)
class TeamConfig:
    """What the heterogeneous iteration needs beyond :class:`ExplorationConfig`.

    Attributes:
        mav_radius_m: a MAV's radius: air paths keep this far from walls.
        sight_range_m: a UGV sees (and so can track) a MAV within this range, with line of
            sight (Eq. 7; the paper's UGVs carry a Kinect, §V).
        ugv_sensor_range_m: the UGV laser's range, for the floor goals' utility.
        footprint_m: radius of a MAV's depth footprint on a surface, for MAV goals' utility.
        min_separation_m: C of §III-C.3: allotted goals of one layer at least this far apart.
        mav_goal_spacing_m: distance between the goals sampled on one MAV frontier.
        max_mav_goals: most MAV goals per iteration (the paper's frontier-cluster bound).
        utility_rays: rays cast per floor goal for its utility.
        ugv_horizon_m: how far a UGV drives per iteration (the agents' ``horizon_m``): a
            passive MAV follows its UGV that far.
        utility: ``"cells"`` (V = the cells the sensor would see, as §III-C defines it) or
            ``"uniform"`` (V = 1 for every goal: only distance matters).
        mav_blacklist_radius_m: a MAV goal reached (or found unreachable) that is still a
            frontier bans goals this close (smaller than the floor's: a footprint is small).
        max_pocket_m2: the largest enclosed unknown pocket of the floor map a MAV is sent to
            look at (:func:`pocket_goals`); ``pocket_reach_m``: how far from it it may hover.
    """

    mav_radius_m: float = 0.15
    sight_range_m: float = 4.0
    ugv_sensor_range_m: float = 8.0
    footprint_m: float = 0.5
    min_separation_m: float = 1.0
    mav_goal_spacing_m: float = 0.6
    max_mav_goals: int = 40
    utility_rays: int = 32
    ugv_horizon_m: float = 5.0
    utility: str = "cells"
    mav_blacklist_radius_m: float = 0.2
    max_pocket_m2: float = 4.0
    pocket_reach_m: float = 1.5

    def __post_init__(self) -> None:
        for name in (
            "mav_radius_m",
            "sight_range_m",
            "ugv_sensor_range_m",
            "footprint_m",
            "min_separation_m",
            "mav_blacklist_radius_m",
            "max_pocket_m2",
            "pocket_reach_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise CoordinatorError(f"{name} must be a finite number >= 0, got {value}")
        if not (math.isfinite(self.mav_goal_spacing_m) and self.mav_goal_spacing_m > 0):
            raise CoordinatorError(
                f"mav_goal_spacing_m must be a finite number > 0, got {self.mav_goal_spacing_m}"
            )
        if self.max_mav_goals < 1 or self.utility_rays < 1:
            raise CoordinatorError("max_mav_goals and utility_rays must be >= 1")
        if not (math.isfinite(self.ugv_horizon_m) and self.ugv_horizon_m > 0):
            raise CoordinatorError(f"ugv_horizon_m must be > 0, got {self.ugv_horizon_m}")
        if self.utility not in UTILITIES:
            raise CoordinatorError(f"utility must be one of {UTILITIES}, got {self.utility!r}")


class _CostOnly:
    """An allocator that assigns nothing: the floor planner's costs are all that is asked."""

    name = "cost-only"

    def allocate(self, problem: AllocationProblem) -> Allocation:
        return Allocation(goal_of=dict.fromkeys(problem.robot_ids))


def air_map(floor: npt.NDArray[np.int8], elevated: npt.NDArray[np.int8]) -> npt.NDArray[np.int8]:
    """The map a MAV flies on: the floor map with every elevated cell (>= DETECTED) free, and
    the cells next to a mapped surface that nobody has seen, from above or from the floor (a
    desk's interior: the lasers stop at its edges); walls a laser saw stay walls."""
    grid, ground = np.asarray(elevated), np.asarray(floor)
    air = np.array(ground, dtype=np.int8, copy=True)
    near_surface = ndimage.binary_dilation(grid == SURFACE, structure=np.ones((3, 3), dtype=bool))
    air[(grid >= DETECTED) | ((grid == UNKNOWN) & (ground == UNKNOWN) & near_surface)] = FREE
    return air


def walls(floor: npt.NDArray[np.int8], elevated: npt.NDArray[np.int8]) -> npt.NDArray[np.bool_]:
    """Cells that block a UGV's sight of a MAV: occupied or unknown on the floor, unless an
    elevated surface (a MAV flies above desks). Unknown blocks because it may hide a wall:
    a watcher the program counts on must really see the MAV."""
    blocked: npt.NDArray[np.bool_] = (np.asarray(floor) != FREE) & (np.asarray(elevated) < DETECTED)
    return blocked


def unmapped_surface(
    floor: npt.NDArray[np.int8], elevated: npt.NDArray[np.int8]
) -> npt.NDArray[np.bool_]:
    """Cells that are, or may be, surface still to map from above: DETECTED cells, and cells
    unknown from above that the floor does not show free (a desk's interior: the UGVs'
    lasers stop at its edges) next to a mapped surface cell."""
    grid, ground = np.asarray(elevated), np.asarray(floor)
    eight = np.ones((3, 3), dtype=bool)
    hidden = (grid == UNKNOWN) & (ground != FREE)
    near_surface = ndimage.binary_dilation(grid == SURFACE, structure=eight)
    result: npt.NDArray[np.bool_] = (grid == DETECTED) | (hidden & near_surface)
    return result


def mav_frontier_goals(
    elevated: npt.NDArray[np.int8],
    geometry: GridGeometry,
    *,
    floor: npt.NDArray[np.int8] | None = None,
    spacing_m: float,
    max_goals: int,
    first_id: int = 0,
) -> list[Goal]:
    """Goals on the MAV frontiers of the elevated layer (Dewan et al. 2013 §III-B).

    * Passive MAV frontiers: 8-connected groups of DETECTED cells touching no mapped surface
      (a region the sonar found that nobody has mapped); goals on the group's cells.
    * Active MAV frontiers: the contour of a blob being mapped: mapped surface cells next
      to :func:`unmapped_surface` cells, and DETECTED cells touching a mapped surface; goals
      on those cells (surface cells, so a MAV can hover there; its footprint reaches in).

    Each group's cells are binned into squares of ``spacing_m`` and each bin's goal is its
    cell nearest the bin's mean. Goals of the largest groups come first; at most
    ``max_goals`` are kept. Without ``floor`` only DETECTED cells count as unmapped.
    """
    grid = np.asarray(elevated)
    eight = np.ones((3, 3), dtype=bool)
    ground = np.full(grid.shape, FREE, dtype=np.int8) if floor is None else np.asarray(floor)
    surface = grid == SURFACE
    todo = unmapped_surface(ground, grid)
    detected = grid == DETECTED
    touching = ndimage.binary_dilation(surface, structure=eight)
    contour = surface & ndimage.binary_dilation(todo, structure=eight)
    groups, _ = ndimage.label(detected, structure=eight)
    being_mapped = np.isin(groups, np.unique(groups[detected & touching])) & detected
    passive_cells = detected & ~being_mapped
    active_cells = contour | being_mapped
    goals: list[Goal] = []
    stride = max(1, round(spacing_m / geometry.resolution_m))
    for cells, kind in ((active_cells, "mav_active"), (passive_cells, "mav_passive")):
        if not cells.any():
            continue
        labels, count = ndimage.label(cells, structure=eight)
        iy, ix = np.nonzero(cells)
        lab = labels[iy, ix]
        order = np.argsort(-np.bincount(lab, minlength=count + 1)[1:], kind="stable") + 1
        for group in order.tolist():
            mask = lab == group
            gx, gy = ix[mask], iy[mask]
            bins = (gy // stride) * (geometry.width // stride + 1) + gx // stride
            for b in np.unique(bins).tolist():
                sel = bins == b
                bx, by = gx[sel], gy[sel]
                k = int(np.argmin((bx - bx.mean()) ** 2 + (by - by.mean()) ** 2))
                cell = (int(bx[k]), int(by[k]))
                goals.append(
                    Goal(
                        frontier_id=first_id + group + (0 if kind == "mav_active" else 500_000),
                        cell=cell,
                        xy_m=geometry.cell_to_world(*cell),
                        kind=kind,
                    )
                )
                if len(goals) >= max_goals:
                    return goals
    return goals


def pocket_goals(
    floor: npt.NDArray[np.int8],
    elevated: npt.NDArray[np.int8],
    geometry: GridGeometry,
    *,
    max_area_m2: float,
) -> list[Goal]:
    """Passive MAV goals at enclosed pockets of the floor map: connected unknown cells, not
    seen from above, walled in (no free floor cell next to them), off the map's border and at
    most ``max_area_m2`` large (largest first). A desk looks exactly like this to a UGV's
    laser: an occupied outline around an inside it cannot see. Dewan et al. 2013 leave the
    detection of elevated regions to the MAVs' sonar (§III-B); without pockets, a desk that
    only a UGV without a MAV passed was never mapped (seen in runs). A pillar's pocket goes
    too: the depth sensor then sees no surface there."""
    ground, grid = np.asarray(floor), np.asarray(elevated)
    hidden = (ground == UNKNOWN) & (grid == UNKNOWN)
    if not hidden.any():
        return []
    eight = np.ones((3, 3), dtype=bool)
    labels, count = ndimage.label(hidden, structure=eight)
    max_cells = max_area_m2 / geometry.resolution_m**2
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    border = set(
        np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])).tolist()
    )
    # A pocket next to a free floor cell is an unexplored area, not a desk's inside.
    near_free = ndimage.grey_dilation(labels, footprint=eight)[ground == FREE]
    open_to_floor = set(np.unique(near_free).tolist())
    goals: list[Goal] = []
    for group in (np.argsort(-sizes[1:], kind="stable") + 1).tolist():
        if sizes[group] > max_cells or group in border or group in open_to_floor:
            continue
        iy, ix = np.nonzero(labels == group)
        k = int(np.argmin((ix - ix.mean()) ** 2 + (iy - iy.mean()) ** 2))
        cell = (int(ix[k]), int(iy[k]))
        goals.append(
            Goal(
                frontier_id=POCKET_ID + group,
                cell=cell,
                xy_m=geometry.cell_to_world(*cell),
                kind="mav_passive",
            )
        )
    return goals


def pocket_sizes(floor: npt.NDArray[np.int8], elevated: npt.NDArray[np.int8]) -> dict[int, int]:
    """Cells of each hidden pocket by its goals' frontier id (see :func:`pocket_goals`)."""
    hidden = (np.asarray(floor) == UNKNOWN) & (np.asarray(elevated) == UNKNOWN)
    labels, count = ndimage.label(hidden, structure=np.ones((3, 3), dtype=bool))
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    return {POCKET_ID + g: int(sizes[g]) for g in range(1, count + 1)}


def floor_utility(
    floor: npt.NDArray[np.int8],
    geometry: GridGeometry,
    cells: Sequence[tuple[int, int]],
    *,
    range_m: float,
    rays: int,
) -> npt.NDArray[np.float64]:
    """Unknown floor cells a laser at each cell would cross: rays to ``range_m`` that stop at
    the first cell known occupied (unknown cells are crossed: the laser finds out)."""
    grid = np.asarray(floor)
    if not cells:
        return np.zeros(0)
    res = geometry.resolution_m
    # Samples every UTILITY_STEP_M (or every cell on coarser maps): V only ranks goals, and
    # at 0.03 m a sample per cell made the ray cast most of a building-scale iteration.
    stride = max(1.0, UTILITY_STEP_M / res)
    steps = max(1, int(range_m / (res * stride)))
    angles = np.linspace(0.0, 2 * math.pi, rays, endpoint=False)
    t = np.arange(1, steps + 1, dtype=np.float64) * stride
    origin = np.array(cells, dtype=np.float64) + 0.5  # (G, 2) in cells
    px = origin[:, 0, None, None] + np.cos(angles)[None, :, None] * t[None, None, :]
    py = origin[:, 1, None, None] + np.sin(angles)[None, :, None] * t[None, None, :]
    ix = np.floor(px).astype(np.int64)
    iy = np.floor(py).astype(np.int64)
    inside = (ix >= 0) & (ix < geometry.width) & (iy >= 0) & (iy < geometry.height)
    values = np.full(ix.shape, OCCUPIED, dtype=np.int8)
    values[inside] = grid[iy[inside], ix[inside]]
    stopped = np.cumsum(values == OCCUPIED, axis=2) > 0
    seen_unknown = (values == UNKNOWN) & ~stopped
    # Each sample stands for the area its ray sweeps there (ray spacing grows with range),
    # in cells: arc (2 pi t / rays) times the step (stride).
    weight = (2 * math.pi * t / rays * stride)[None, None, :]
    return np.asarray((seen_unknown * weight).sum(axis=(1, 2)), dtype=np.float64)


def _footprint_utility(
    todo: npt.NDArray[np.bool_], cells: Sequence[tuple[int, int]], radius_cells: int
) -> npt.NDArray[np.float64]:
    """Cells still to map (``todo``) within a square of ``radius_cells`` around each cell."""
    detected = np.asarray(todo).astype(np.int64)
    table = np.zeros((detected.shape[0] + 1, detected.shape[1] + 1), dtype=np.int64)
    table[1:, 1:] = detected.cumsum(0).cumsum(1)
    out = np.empty(len(cells))
    h, w = detected.shape
    for i, (cx, cy) in enumerate(cells):
        x0, x1 = max(0, cx - radius_cells), min(w, cx + radius_cells + 1)
        y0, y1 = max(0, cy - radius_cells), min(h, cy + radius_cells + 1)
        out[i] = table[y1, x1] - table[y0, x1] - table[y1, x0] + table[y0, x0]
    return out


def _not_near(
    goals: list[Goal], points: Sequence[tuple[float, float]], radius_m: float
) -> list[Goal]:
    """The goals farther than ``radius_m`` from every point (a MAV's blacklist)."""
    if not points or not goals:
        return goals
    pts = np.asarray(points, dtype=np.float64)
    return [
        g
        for g in goals
        if bool((np.hypot(pts[:, 0] - g.xy_m[0], pts[:, 1] - g.xy_m[1]) > radius_m).all())
    ]


#: How far from a MAV goal a UGV's watch places are looked for.
_WATCH_REACH_M = 2.5


def _watch_goals(
    floor: npt.NDArray[np.int8], geometry: GridGeometry, mav_goals: Sequence[Goal], radius_m: float
) -> list[Goal]:
    """For each MAV goal, places a UGV can stand to see a MAV there: in each of the four
    quadrants around it, the known-free floor cell nearest to it with the UGV's clearance
    (within :data:`_WATCH_REACH_M`). Several directions, because a desk or a wall may hide the
    goal from one side (the program picks a place that does see it, Eq. 7). One goal per
    distinct cell."""
    grid = np.asarray(floor)
    res = geometry.resolution_m
    reach = max(1, math.ceil(_WATCH_REACH_M / res))
    pad = math.ceil(radius_m / res) + 1
    seen: set[tuple[int, int]] = set()
    out: list[Goal] = []
    for goal in mav_goals:
        gx, gy = goal.cell
        x0, x1 = max(0, gx - reach - pad), min(geometry.width, gx + reach + pad + 1)
        y0, y1 = max(0, gy - reach - pad), min(geometry.height, gy + reach + pad + 1)
        window = grid[y0:y1, x0:x1]
        occupied = window == OCCUPIED
        clearance = (
            ndimage.distance_transform_edt(~occupied, sampling=res)
            if occupied.any()
            else np.full(window.shape, np.inf)
        )
        ys, xs = np.nonzero((window == FREE) & (clearance > radius_m))
        dx, dy = xs + x0 - gx, ys + y0 - gy
        d2 = dx * dx + dy * dy
        for quadrant in (
            (dx >= 0) & (dy > 0),
            (dx > 0) & (dy <= 0),
            (dx <= 0) & (dy < 0),
            (dx < 0) & (dy >= 0),
        ):
            near = np.flatnonzero(quadrant & (d2 <= reach * reach))
            if near.size == 0:
                continue
            k = int(near[np.argmin(d2[near])])
            cell = (int(xs[k] + x0), int(ys[k] + y0))
            if cell in seen:
                continue
            seen.add(cell)
            xy_m = geometry.cell_to_world(*cell)
            out.append(Goal(frontier_id=goal.frontier_id, cell=cell, xy_m=xy_m))
    return out


@dataclass(frozen=True, slots=True, kw_only=True)
class MavStatus:
    """A MAV as the team planner sees it: its state and the UGV it pairs with (§III-C.2)."""

    state: str
    follows: str


class TeamPlanner:
    """Plans UGV+MAV iterations on one geometry, keeping its grids between iterations."""

    def __init__(
        self,
        geometry: GridGeometry,
        config: ExplorationConfig,
        team: TeamConfig | None = None,
    ) -> None:
        self.geometry = geometry
        self.config = config
        self.team = team or TeamConfig()
        self.floor: IterationPlanner = make_planner(geometry, config)
        self._air: CoarsePlanner | None = None

    @property
    def air(self) -> CoarsePlanner:
        """The MAVs' planner on the air map, built at the first iteration with a MAV (its
        grids cost about 16 bytes a cell: a UGV-only run does not pay for them)."""
        if self._air is None:
            self._air = CoarsePlanner(
                self.geometry, self.team.mav_radius_m, self.config.planning_cell_m
            )
        return self._air

    @property
    def planning_cell_m(self) -> float:
        """The floor planner's cell."""
        return self.floor.planning_cell_m

    def plan(
        self,
        floor: npt.NDArray[np.int8],
        elevated: npt.NDArray[np.int8],
        robots: Sequence[RobotState],
        *,
        allocator: Allocator,
        mavs: Mapping[str, MavStatus],
        blacklist_xy: Sequence[tuple[float, float]] = (),
        mav_blacklist_xy: Sequence[tuple[float, float]] = (),
    ) -> IterationPlan:
        """Goals of both layers, their costs, utilities and visibility, and one allocation.

        The problem's agents are the UGVs then the MAVs, each in the order given; its goals
        the floor frontiers' goals, the UGVs' watch places (one near each MAV goal, from
        which a UGV can see a MAV there: Eq. 7 needs a UGV goal or position that sees it;
        without them a MAV goal far from every floor frontier could never be watched), then
        the MAV goals.

        Raises:
            CoordinatorError: a MAV without its status, or a passive MAV following a robot
                that is no UGV of this iteration.
        """
        geo, team = self.geometry, self.team
        ugvs = [r for r in robots if r.kind != "mav"]
        flyers = [r for r in robots if r.kind == "mav"]
        ugv_ids = {r.agent_id for r in ugvs}
        for r in flyers:
            status = mavs.get(r.agent_id)
            if status is None:
                raise CoordinatorError(f"MAV {r.agent_id} has no state")
            if status.state == "passive" and status.follows not in ugv_ids:
                raise CoordinatorError(
                    f"passive MAV {r.agent_id} follows {status.follows!r}, not a UGV here"
                )
        t0 = time.perf_counter()
        mav_goals: list[Goal] = []
        watch: list[Goal] = []
        if flyers:
            self.air.update(air_map(floor, elevated))
            mav_goals = self._hover_cells(
                mav_frontier_goals(
                    elevated,
                    geo,
                    floor=floor,
                    spacing_m=team.mav_goal_spacing_m,
                    max_goals=team.max_mav_goals,
                    first_id=1_000_000,
                ),
                mav_blacklist_xy,
                reach_m=team.footprint_m,
            )
            room = team.max_mav_goals - len(mav_goals)
            if room > 0:
                mav_goals += self._hover_cells(
                    pocket_goals(floor, elevated, geo, max_area_m2=team.max_pocket_m2)[:room],
                    mav_blacklist_xy,
                    reach_m=team.pocket_reach_m,
                )
            watch = _watch_goals(floor, geo, mav_goals, self.config.robot_radius_m)
        base = self.floor.plan(
            floor, ugvs, allocator=_CostOnly(), blacklist_xy=blacklist_xy, extra_goals=watch
        )
        t1 = time.perf_counter()
        ugv_goals = list(base.problem.goals)
        n_floor = len(ugv_goals) - len(watch)
        goals = ugv_goals + mav_goals
        order = ugvs + flyers
        n_u, n_ug = len(ugvs), len(ugv_goals)
        costs = np.full((len(order), len(goals)), np.inf)
        costs[:n_u, :n_ug] = base.problem.costs_m
        fields: DistanceFields | None = None
        if flyers:
            fields = self.air.distances([self.air.start_cell(r.x_m, r.y_m) for r in flyers])
            if mav_goals:
                costs[n_u:, n_ug:] = fields.costs([g.cell for g in mav_goals])
        t2 = time.perf_counter()
        # An allocator that ignores V (nearest) is spared its cost (most of a building-scale
        # iteration's planning: a ray cast per goal).
        wants_v = getattr(allocator, "uses_utility", True) and team.utility != "uniform"
        utility = np.ones(len(goals))
        if wants_v:
            utility = self._utility(floor, elevated, ugv_goals, mav_goals)
        utility[n_floor:n_ug] = 0.0  # a watch place is worth only the MAV goal it enables
        problem = self._problem(
            order, goals, costs, utility, floor=floor, elevated=elevated, mavs=mavs, fields=fields
        )
        t3 = time.perf_counter()
        allocation = allocator.allocate(problem)
        t4 = time.perf_counter()
        floor_route = base.route

        def route(row: int, goal: tuple[int, int]) -> CellPath:
            if row < n_u:
                return None if floor_route is None else floor_route(row, goal)
            return None if fields is None else self.air.path(fields, row - n_u, goal)

        timings = {k: v for k, v in base.timings_s.items() if k != "allocation"}
        timings.update(floor=t1 - t0, air=t2 - t1, utility=t3 - t2, allocation=t4 - t3)
        return IterationPlan(
            frontiers=base.frontiers,
            problem=problem,
            allocation=allocation,
            planning_cell_m=base.planning_cell_m,
            timings_s=timings,
            route=route,
            watch_goals=frozenset(range(n_floor, n_ug)),
        )

    def _hover_cells(
        self, goals: list[Goal], blacklist_xy: Sequence[tuple[float, float]], *, reach_m: float
    ) -> list[Goal]:
        """MAV goals moved to the nearest cell a MAV may hover over (its radius clear of
        walls) within ``reach_m`` (the depth footprint for a frontier, so it still covers
        the frontier cell); goals with none, or near a blacklisted place, are dropped; one
        goal per hover cell."""
        out: list[Goal] = []
        seen: set[tuple[int, int]] = set()
        for goal in goals:
            cell = self.air.nearest_passable(goal.cell, max_distance_m=reach_m)
            if cell is None or cell in seen:
                continue
            seen.add(cell)
            xy = self.geometry.cell_to_world(*cell)
            out.append(Goal(frontier_id=goal.frontier_id, cell=cell, xy_m=xy, kind=goal.kind))
        return _not_near(out, blacklist_xy, self.team.mav_blacklist_radius_m)

    def _utility(
        self,
        floor: npt.NDArray[np.int8],
        elevated: npt.NDArray[np.int8],
        ugv_goals: list[Goal],
        mav_goals: list[Goal],
    ) -> npt.NDArray[np.float64]:
        """V(j) for the floor goals (laser rays) then the MAV goals (footprint; a pocket is
        worth its size)."""
        team, geo = self.team, self.geometry
        utility = np.concatenate(
            [
                floor_utility(
                    floor,
                    geo,
                    [g.cell for g in ugv_goals],
                    range_m=team.ugv_sensor_range_m,
                    rays=team.utility_rays,
                ),
                _footprint_utility(
                    unmapped_surface(floor, elevated),
                    [g.cell for g in mav_goals],
                    max(1, round(team.footprint_m / geo.resolution_m)),
                ),
            ]
        )
        if any(g.frontier_id >= POCKET_ID for g in mav_goals):
            pockets = pocket_sizes(floor, elevated)
            for j, goal in enumerate(mav_goals, start=len(ugv_goals)):
                if goal.frontier_id >= POCKET_ID:
                    utility[j] = max(utility[j], float(pockets.get(goal.frontier_id, 0)))
        return utility

    def cell_of(self, robot: RobotState) -> tuple[int, int]:
        """The grid cell a robot stands on (clamped onto the grid)."""
        return self._ugv_cell(robot)

    def _ugv_cell(self, robot: RobotState) -> tuple[int, int]:
        geo = self.geometry
        ix, iy = geo.world_to_cell(robot.x_m, robot.y_m)
        return min(max(ix, 0), geo.width - 1), min(max(iy, 0), geo.height - 1)

    def _problem(
        self,
        order: Sequence[RobotState],
        goals: list[Goal],
        costs: npt.NDArray[np.float64],
        utility: npt.NDArray[np.float64],
        *,
        floor: npt.NDArray[np.int8],
        elevated: npt.NDArray[np.int8],
        mavs: Mapping[str, MavStatus],
        fields: DistanceFields | None,
    ) -> AllocationProblem:
        team, geo = self.team, self.geometry
        kinds = tuple(r.kind if r.kind == "mav" else "ugv" for r in order)
        has_mav = "mav" in kinds
        states = tuple(mavs[r.agent_id].state if r.kind == "mav" else None for r in order)
        follows = tuple(mavs[r.agent_id].follows if r.kind == "mav" else None for r in order)
        ff = cf = rendezvous = None
        if has_mav and goals:
            ff, cf = visibility_pairs(
                walls(floor, elevated),
                resolution_m=geo.resolution_m,
                range_m=team.sight_range_m,
                goals=goals,
                kinds=kinds,
                robot_cells=[self._ugv_cell(r) for r in order],
            )
        if has_mav:
            rendezvous = self._rendezvous(order, kinds, fields)
        return AllocationProblem(
            robot_ids=tuple(r.agent_id for r in order),
            kinds=kinds,
            goals=tuple(goals),
            costs_m=costs,
            utility=utility,
            mav_states=states if has_mav else (),
            follows=follows if has_mav else (),
            ff_visible=ff,
            cf_visible=cf,
            min_separation_m=team.min_separation_m,
            rendezvous_m=rendezvous,
        )

    def _rendezvous(
        self, order: Sequence[RobotState], kinds: tuple[str, ...], fields: DistanceFields | None
    ) -> npt.NDArray[np.float64]:
        """[k, i]: the air distance MAV i flies to UGV k (inf where k is no UGV)."""
        n = len(order)
        out = np.full((n, n), np.inf)
        ugv_rows = [k for k in range(n) if kinds[k] == "ugv"]
        mav_rows = [i for i in range(n) if kinds[i] == "mav"]
        if fields is None or not ugv_rows:
            return out
        ugv_cells = [self._ugv_cell(order[k]) for k in ugv_rows]
        to_ugvs = fields.costs(ugv_cells)  # (mavs, ugvs)
        for m, i in enumerate(mav_rows):
            for u, k in enumerate(ugv_rows):
                out[k, i] = to_ugvs[m, u]
        return out
