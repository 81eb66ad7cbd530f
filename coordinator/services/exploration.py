"""The exploration coordinator: fuses maps, tracks presence, allocates, runs iterations.

Sync mode (DESIGN.md "Iteration semantics"): each iteration broadcasts the fused map,
assigns goals, then waits for every live agent's report (with a deadline) and for the map
deltas the reports announce. Agents that vanish (liveliness) are dropped from the wait and
their goals go back to the pool; an agent that comes back (a new session and epoch) is
included from the next iteration on, and what it mapped before stays in the map.
"""

from __future__ import annotations

import functools
import logging
import math
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from coordinator.allocation import Allocator
from coordinator.errors import CoordinatorError
from coordinator.exploration import ExplorationConfig, IterationPlan, RobotState, plan_iteration
from gridmap.errors import GridMapError
from gridmap.replica import MapReplica, MapWriter
from protocol import codec, keys
from protocol.config import load_config
from protocol.errors import BusError, ProtocolError
from protocol.grid import UNKNOWN, GridGeometry
from protocol.loop import Clock, OwnerLoop
from protocol.messages import AgentStatus, Assignment, CoordStatus, MapDelta, Report
from protocol.port import BusPort, PendingQuery

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True, kw_only=True)
class CoordinatorConfig:
    """Parameters of the coordinator service."""

    fleet: str = "default"
    expected_agents: int = 1
    max_iterations: int = 1000
    join_timeout_s: float = 60.0
    report_timeout_s: float = 30.0
    map_wait_s: float = 2.0
    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)
    epoch: int = 0

    def __post_init__(self) -> None:
        keys.check_chunk(self.fleet, "fleet")
        if self.expected_agents < 1:
            raise CoordinatorError(f"expected_agents must be >= 1, got {self.expected_agents}")
        if self.max_iterations < 1:
            raise CoordinatorError(f"max_iterations must be >= 1, got {self.max_iterations}")
        for name in ("join_timeout_s", "report_timeout_s", "map_wait_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise CoordinatorError(f"{name} must be > 0, got {value}")

    @classmethod
    def from_file(cls, path: str | Path) -> CoordinatorConfig:
        """Load from a TOML file of field names (missing keys keep their defaults)."""
        return load_config(cls, path)


@dataclass(slots=True)
class AgentRecord:
    """What the coordinator knows of one agent id."""

    agent_id: str
    kind: str = "ugv"
    epoch: int = -1
    x_m: float = 0.0
    y_m: float = 0.0
    ready: bool = False
    distance_m: float = 0.0
    path: list[npt.NDArray[np.float32]] = field(default_factory=list)
    start_xy: tuple[float, float] | None = None
    drops: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class IterationInfo:
    """Progress of the run after one iteration."""

    iteration: int
    known_cells: int
    frontiers: int
    live_agents: int
    cells: npt.NDArray[np.int8] | None = None


@dataclass(slots=True, kw_only=True)
class RunResult:
    """Everything a run produced."""

    completed: bool
    iterations: int
    agents: dict[str, AgentRecord]
    cells: npt.NDArray[np.int8]
    geometry: GridGeometry
    iteration_times_s: list[float]
    allocation_times_s: list[float]
    rejected: Counter[str]
    wall_time_s: float
    frontier_cells: npt.NDArray[np.int64]


class ExplorationCoordinator:
    """Runs a sync-mode exploration over a bus."""

    def __init__(
        self,
        bus: BusPort,
        config: CoordinatorConfig,
        geometry: GridGeometry,
        allocator: Allocator,
        *,
        progress: Callable[[IterationInfo], None] | None = None,
        clock: Clock = time.monotonic,
    ) -> None:
        self.bus = bus
        self.config = config
        self.geometry = geometry
        self.allocator = allocator
        self.progress = progress
        self.loop = OwnerLoop(
            bus,
            name="coordinator",
            rejects=(ProtocolError, CoordinatorError, GridMapError),
            clock=clock,
        )
        self.clock = clock
        #: Every agent's map, fused; ``_sent`` is the map as broadcast, which plans are made on.
        self.fusion = MapReplica(geometry)
        self._sent = MapWriter(keys.COORD_ID, config.epoch, geometry)
        self.agents: dict[str, AgentRecord] = {}
        self.rejected = self.loop.rejected
        self._reports: dict[str, Report] = {}
        self._iteration = 0
        self._blacklist: list[tuple[float, float]] = []
        self._assigned_goal: dict[str, tuple[float, float]] = {}
        self._finishing = False
        fleet = config.fleet
        self._k_map = keys.coord_key(fleet, "map")
        self._k_status = keys.coord_key(fleet, "status")

    # -- wiring ---------------------------------------------------------------------------

    def _declare(self) -> None:
        fleet = self.config.fleet
        self.loop.subscribe(keys.all_agents_key(fleet, "map"), self._take_delta)
        self.loop.subscribe(keys.all_agents_key(fleet, "status"), self._take_status)
        self.loop.subscribe(keys.all_agents_key(fleet, "report"), self._take_report)
        self.loop.watch(
            keys.alive_pattern(fleet, "agent"), on_join=self._record, on_drop=self._dropped
        )
        self.loop.serve(keys.coord_key(fleet, "map/snapshot"), self._answer_snapshot)
        self.bus.publisher(self._k_map, "map")
        self.bus.publisher(self._k_status, "control")
        self.bus.declare_token(keys.alive_key(fleet, "coordinator", keys.COORD_ID, self.bus.zid))

    def _record(self, agent_id: str) -> AgentRecord:
        if agent_id not in self.agents:
            self.agents[agent_id] = AgentRecord(agent_id=agent_id)
        return self.agents[agent_id]

    def _alive(self, agent_id: str) -> bool:
        return self.loop.presence.alive(agent_id)

    def _sender(self, key: str, agent_id: str) -> None:
        if keys.parse_agent_key(key).agent_id != agent_id:
            raise ProtocolError(f"message from {agent_id!r} published on {key!r}")

    def _dropped(self, agent_id: str) -> None:
        record = self._record(agent_id)
        record.ready = False
        record.drops += 1
        goal = self._assigned_goal.pop(agent_id, None)
        if not self._finishing:
            log.info("agent %s left; its goal %s returns to the pool", agent_id, goal)

    def _take_delta(self, key: str, payload: bytes) -> None:
        delta = codec.decode(payload, MapDelta)
        self._sender(key, delta.agent_id)
        self.fusion.offer(delta)

    def _take_status(self, key: str, payload: bytes) -> None:
        status = codec.decode(payload, AgentStatus)
        self._sender(key, status.agent_id)
        record = self._record(status.agent_id)
        if status.epoch < record.epoch:
            return
        if status.epoch > record.epoch:
            record.epoch = status.epoch
            record.x_m, record.y_m = status.x_m, status.y_m
            if record.start_xy is None:
                record.start_xy = (status.x_m, status.y_m)
        record.kind = status.kind
        if status.state == "ready" and self._alive(status.agent_id):
            record.ready = True

    def _take_report(self, key: str, payload: bytes) -> None:
        report = codec.decode(payload, Report)
        self._sender(key, report.agent_id)
        record = self._record(report.agent_id)
        if report.epoch != record.epoch or report.iteration != self._iteration:
            return
        if report.agent_id in self._reports:
            return
        self._reports[report.agent_id] = report
        record.x_m, record.y_m = report.x_m, report.y_m
        record.distance_m += report.distance_m
        if report.path_xy.size:
            record.path.append(report.path_xy.copy())
        if report.outcome in ("reached", "unreachable"):
            goal = self._assigned_goal.get(report.agent_id)
            if goal is not None:
                # A goal reached or found unreachable that is still a frontier next time
                # cannot be resolved by going there again (explore_lite blacklists it too).
                self._blacklist.append(goal)

    def _answer_snapshot(self, request: PendingQuery) -> bytes | None:
        # The map as last broadcast, so that an agent that resyncs plans on exactly the map
        # the coordinator planned on; nothing before the first broadcast (which is one).
        snap = self._sent.snapshot()
        return None if snap is None else codec.encode(snap)

    # -- the run --------------------------------------------------------------------------

    def _live(self) -> list[AgentRecord]:
        return sorted(
            (r for r in self.agents.values() if self._alive(r.agent_id) and r.ready),
            key=lambda r: r.agent_id,
        )

    def _reported(self, waiting: set[str]) -> bool:
        return all(a in self._reports or not self._alive(a) for a in waiting)

    def _maps_in(self, wanted: dict[str, tuple[int, int]]) -> bool:
        return all(
            self.fusion.fused_through(agent, epoch) >= seq
            for agent, (epoch, seq) in wanted.items()
            if self._alive(agent)
        )

    def _await_maps(self, wanted: dict[str, tuple[int, int]]) -> None:
        """Wait for announced deltas; resync from the agent itself if they do not come."""
        if self.loop.pump(lambda: self._maps_in(wanted), self.config.map_wait_s):
            return
        for agent, (epoch, seq) in wanted.items():
            if self.fusion.fused_through(agent, epoch) >= seq or not self._alive(agent):
                continue
            log.info(
                "resyncing the map of %s (fused %d, wants %d)",
                agent,
                self.fusion.fused_through(agent, epoch),
                seq,
            )
            key = keys.agent_resync_key(self.config.fleet, agent)
            try:
                replies = self.bus.query(key, timeout_s=self.config.map_wait_s)
            except BusError as exc:  # a link outage: the next iteration's wait retries
                log.warning("resync query to %s failed: %s", agent, exc)
                continue
            for payload in replies:
                try:
                    delta = codec.decode(payload, MapDelta)
                    if delta.agent_id != agent or not delta.snapshot:
                        raise ProtocolError(f"bad resync answer from {agent}")
                    self.fusion.offer(delta)
                except self.loop.rejects as exc:
                    self.loop.reject(exc, key)

    def _wait_for_fleet(self) -> None:
        expected = self.config.expected_agents
        joined = self.loop.pump(lambda: len(self._live()) >= expected, self.config.join_timeout_s)
        if not joined:
            raise CoordinatorError(
                f"only {len(self._live())} of {expected} agents joined within "
                f"{self.config.join_timeout_s} s"
            )
        self._await_maps({r.agent_id: (r.epoch, 0) for r in self._live()})

    def _broadcast_map(self) -> None:
        delta = self._sent.delta(self.fusion.cells)
        self.bus.put(self._k_map, codec.encode(delta), "map")

    def _publish_status(self, state: str) -> None:
        status = CoordStatus(
            iteration=self._iteration,
            state=state,  # type: ignore[arg-type]  # one of the RunState literals
            agents=tuple(r.agent_id for r in self._live()),
        )
        self.bus.put(self._k_status, codec.encode(status), "control")

    def _assign(self, plan: IterationPlan, robots: list[AgentRecord]) -> None:
        for record in robots:
            goal = plan.goal_for(record.agent_id)
            if goal is None:
                self._assigned_goal.pop(record.agent_id, None)
            else:
                self._assigned_goal[record.agent_id] = goal.xy_m
            assignment = Assignment(
                iteration=self._iteration,
                agent_id=record.agent_id,
                has_goal=goal is not None,
                goal_x_m=0.0 if goal is None else goal.xy_m[0],
                goal_y_m=0.0 if goal is None else goal.xy_m[1],
                expires_s=self.config.report_timeout_s,
                map_seq=self._sent.seq,
                frontier_id=-1 if goal is None else goal.frontier_id,
            )
            key = keys.agent_key(self.config.fleet, record.agent_id, "assign")
            self.bus.put(key, codec.encode(assignment), "control")

    def _finish(self) -> None:
        """Say "done" until every agent has left (agents exit on it), for a short while."""
        self._finishing = True
        self.loop.send_off(lambda: self._publish_status("done"), self.config.map_wait_s)

    def run(self, stop: threading.Event | None = None) -> RunResult:
        """Run iterations until no reachable frontier is left or ``max_iterations``."""
        started = self.clock()
        self._declare()
        self._wait_for_fleet()
        iteration_times: list[float] = []
        allocation_times: list[float] = []
        completed = False
        plan: IterationPlan | None = None
        while self._iteration < self.config.max_iterations:
            if stop is not None and stop.is_set():
                break
            t0 = self.clock()
            self.loop.drain()
            robots = self._live()
            if not robots:
                log.warning("no live agent left: stopping")
                break
            self._broadcast_map()
            cells = self._sent.cells
            states = [
                RobotState(agent_id=r.agent_id, kind=r.kind, x_m=r.x_m, y_m=r.y_m) for r in robots
            ]
            t_alloc = self.clock()
            plan = plan_iteration(
                cells,
                self.geometry,
                states,
                allocator=self.allocator,
                config=self.config.exploration,
                blacklist_xy=self._blacklist,
            )
            allocation_times.append(self.clock() - t_alloc)
            if not plan.any_reachable:
                completed = True
                break
            self._reports = {}
            self._publish_status("running")
            self._assign(plan, robots)
            waiting = {r.agent_id for r in robots}
            self.loop.pump(functools.partial(self._reported, waiting), self.config.report_timeout_s)
            missing = sorted(a for a in waiting if a not in self._reports and self._alive(a))
            if missing:
                log.warning("iteration %d: no report from %s in time", self._iteration, missing)
            self._await_maps(
                {a: (self.agents[a].epoch, r.last_map_seq) for a, r in self._reports.items()}
            )
            iteration_times.append(self.clock() - t0)
            if self.progress is not None:
                self.progress(
                    IterationInfo(
                        iteration=self._iteration,
                        known_cells=int((cells != UNKNOWN).sum()),
                        frontiers=len(plan.frontiers),
                        live_agents=len(robots),
                        cells=cells,
                    )
                )
            self._iteration += 1
        self._broadcast_map()
        self._finish()
        frontier_cells = (
            np.concatenate([f.cells for f in plan.frontiers])
            if plan is not None and plan.frontiers
            else np.zeros((0, 2), dtype=np.int64)
        )
        return RunResult(
            completed=completed,
            iterations=self._iteration,
            agents=dict(sorted(self.agents.items())),
            cells=self.fusion.cells.copy(),
            geometry=self.geometry,
            iteration_times_s=iteration_times,
            allocation_times_s=allocation_times,
            rejected=self.rejected,
            wall_time_s=self.clock() - started,
            frontier_cells=frontier_cells,
        )
