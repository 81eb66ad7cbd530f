"""Record what the coarse iteration planner sees in one exploration, replay it, compare plans.

:func:`record` runs an in-process exploration and keeps every call of the floor planner
(:class:`~coordinator.coarse_iteration.CoarseIterationPlanner`): the fused map (as the cells
that changed since the previous call), the robots, the blacklist and the extra goals.
:func:`replay` feeds the calls, in order, to a fresh planner and returns, per call, what the
plan decided (:func:`fingerprint`: frontiers, goals, costs and the route of every robot to
its cheapest goals). Two planners that give the same fingerprints on a run decide the same
run. Used by ``bench_planning.py --replay`` (tests/coordinator/test_planner_identity.py
checks the same on small built-in worlds, without a bus).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from coordinator.allocation import Goal, NearestAllocator
from coordinator.coarse_iteration import CoarseIterationPlanner
from coordinator.iteration_plan import IterationPlan, RobotState
from gridmap.coarse_planner import CoarsePlanner
from gridmap.distance import DistanceFields
from protocol.grid import GridGeometry

__all__ = [
    "Call",
    "EveryIdFields",
    "Recording",
    "baseline_planner",
    "fingerprint",
    "load",
    "record",
    "replay",
    "save",
]

#: Routes per robot in a fingerprint: to its this many cheapest goals.
ROUTES_PER_ROBOT = 3


@dataclass(frozen=True, slots=True, kw_only=True)
class Call:
    """One call of the floor planner: the cells that changed and the rest of its arguments."""

    flat: npt.NDArray[np.int64]
    values: npt.NDArray[np.int8]
    robots: tuple[RobotState, ...]
    blacklist_xy: tuple[tuple[float, float], ...]
    extra_goals: tuple[Goal, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class Recording:
    """The planner calls of one run on one geometry, with the planner's config."""

    geometry: GridGeometry
    config: Any  # coordinator.exploration.ExplorationConfig
    calls: tuple[Call, ...]

    def maps(self) -> Iterator[npt.NDArray[np.int8]]:
        """The fused map of each call, in order (one array, updated in place)."""
        cells = np.full((self.geometry.height, self.geometry.width), -1, dtype=np.int8)
        for call in self.calls:
            cells.flat[call.flat] = call.values
            yield cells


@contextlib.contextmanager
def _recording(calls: list[Call], configs: list[Any]) -> Iterator[None]:
    original = CoarseIterationPlanner.plan
    previous: dict[int, npt.NDArray[np.int8]] = {}

    def plan(self: CoarseIterationPlanner, cells: Any, robots: Any, **kwargs: Any) -> Any:
        now = np.asarray(cells)
        before = previous.get(id(self))
        if before is None:
            before = np.full(now.shape, -1, dtype=np.int8)
        flat = np.flatnonzero(now != before)
        calls.append(Call(
            flat=flat, values=now.flat[flat].copy(), robots=tuple(robots),
            blacklist_xy=tuple(kwargs.get("blacklist_xy", ())),
            extra_goals=tuple(kwargs.get("extra_goals", ())),
        ))  # fmt: skip
        previous[id(self)] = now.copy()
        configs.append((self.geometry, self.config))
        return original(self, cells, robots, **kwargs)

    CoarseIterationPlanner.plan = plan  # type: ignore[method-assign, assignment]
    try:
        yield
    finally:
        CoarseIterationPlanner.plan = original  # type: ignore[method-assign]


def record(scenario: Any) -> Recording:
    """Run ``scenario`` (a ``sims.scenario.ExploreScenario``) in this process, recording
    every call of its floor planner (one planner per run: a UGV-only scenario)."""
    from sims.explore import explore

    calls: list[Call] = []
    configs: list[Any] = []
    with _recording(calls, configs):
        explore(scenario)
    if not calls:
        raise RuntimeError("the run never called the coarse planner")
    geometry, config = configs[0]
    return Recording(geometry=geometry, config=config, calls=tuple(calls))


def fingerprint(plan: IterationPlan) -> tuple[Any, ...]:
    """What a plan decided: frontiers, goals, costs, allocation, the robots' routes to their
    cheapest goals."""
    costs = plan.problem.costs_m
    routes: list[Any] = []
    for row, robot in enumerate(plan.problem.robot_ids):
        finite = np.flatnonzero(np.isfinite(costs[row]))
        cheapest = finite[np.argsort(costs[row, finite], kind="stable")][:ROUTES_PER_ROBOT]
        for j in cheapest.tolist():
            route = None if plan.route is None else plan.route(row, plan.problem.goals[j].cell)
            routes.append((robot, j, None if route is None else tuple(route)))
    return (
        tuple(plan.frontiers),
        plan.problem.goals,
        costs.tobytes(),
        tuple(sorted(plan.allocation.goal_of.items())),
        tuple(routes),
    )


def replay(
    recording: Recording,
    make: Callable[[GridGeometry, Any], CoarseIterationPlanner] = CoarseIterationPlanner,
    *,
    calls: int | None = None,
    on_plan: Callable[[int, IterationPlan, float], None] | None = None,
) -> list[tuple[Any, ...]]:
    """Fingerprints of a fresh planner's plans for the recorded calls (the first ``calls``).

    ``on_plan`` sees each call's number, plan and planning CPU time (s).
    """
    planner = make(recording.geometry, recording.config)
    allocator = NearestAllocator()
    result: list[tuple[Any, ...]] = []
    for i, (call, cells) in enumerate(zip(recording.calls, recording.maps(), strict=False)):
        if calls is not None and i >= calls:
            break
        start = time.process_time()
        plan = planner.plan(
            cells,
            call.robots,
            allocator=allocator,
            blacklist_xy=call.blacklist_xy,
            extra_goals=call.extra_goals,
        )
        cpu = time.process_time() - start
        if on_plan is not None:
            on_plan(i, plan, cpu)
        result.append(fingerprint(plan))
    return result


def save(recording: Recording, path: Path) -> None:
    """Write a recording (pickle; a local cache for benchmarks, not an interchange format)."""
    import pickle

    path.write_bytes(pickle.dumps(recording, protocol=pickle.HIGHEST_PROTOCOL))


def load(path: Path) -> Recording:
    """Read a recording written by :func:`save`."""
    import pickle

    result: Recording = pickle.loads(path.read_bytes())
    return result


class EveryIdFields(DistanceFields):
    """Distance fields as before the compact graph: Dijkstra on every id of the graph."""

    def _kept_ids(self) -> npt.NDArray[np.int64]:
        return np.arange(self.coarse.nodes)


class _EveryIdGrids(CoarsePlanner):
    def distances(self, starts: Sequence[tuple[int, int] | None]) -> DistanceFields:
        return EveryIdFields(self.coarse, starts)


def baseline_planner(geometry: GridGeometry, config: Any) -> CoarseIterationPlanner:
    """The coarse planner as it was before issue 9's planning work: distance fields on every
    id of the block graph, goals made afresh every plan (the benchmark's baseline)."""
    planner = CoarseIterationPlanner(geometry, config)
    planner.grids = _EveryIdGrids(geometry, config.robot_radius_m, config.planning_cell_m)
    planner.goal_cache = None
    return planner
