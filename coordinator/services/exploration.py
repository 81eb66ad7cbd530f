"""The exploration coordinator: fuses maps, tracks presence, allocates, runs iterations.

Sync mode (DESIGN.md "Iteration semantics"): each iteration broadcasts the fused map,
assigns goals, then waits for every live agent's report (with a deadline) and for the map
deltas the reports announce. Agents that vanish (liveliness) are dropped from the wait and
their goals go back to the pool; an agent that comes back (the same process after a hang or
a partition, or a restart with a new epoch) is planned for again as soon as its status
says "ready", and what it mapped before stays in the map.

The join handshake is the agents' status (:mod:`coordinator.services.admission`): an agent
on another world, or a second live process with a taken id, is refused and told so.

Recovery (DESIGN.md "Bus"): when no agent is live (a router restart cuts everyone off) the
coordinator waits up to ``partition_timeout_s`` for them to return instead of stopping. A
coordinator restarted mid-run rebuilds the fused map from the agents' snapshots (resync
queries) and continues after the last iteration the agents executed. An order whose report
does not come while its agent says "ready" is sent again (a put made before the agent's
subscriber is known is lost, e.g. right after a reconnect). The run state answers queries
on the status key, so an agent that missed a broadcast reads it again. Keeping the fused map
complete is :mod:`coordinator.services.map_upkeep`'s; what a run reports is
:mod:`coordinator.services.run_result`'s (both re-exported here).
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections.abc import Callable
from typing import Final

import numpy as np
import numpy.typing as npt

from coordinator.allocation import Allocator
from coordinator.errors import CoordinatorError
from coordinator.exploration import (
    IterationPlan,
    RobotState,
)
from coordinator.services.admission import Admission, AgentRecord
from coordinator.services.config import CoordinatorConfig
from coordinator.services.map_upkeep import MapUpkeep
from coordinator.services.run_result import IterationInfo, RunResult
from coordinator.services.team import MavTeam
from coordinator.team_planning import TeamPlanner
from gridmap.errors import GridMapError
from gridmap.layered import LayeredReplica
from gridmap.replica import MapWriter
from protocol import codec, keys
from protocol.errors import ProtocolError
from protocol.grid import FREE, UNKNOWN, GridGeometry
from protocol.loop import Clock, OwnerLoop
from protocol.messages import (
    AgentStatus,
    Assignment,
    CoordStatus,
    MapDelta,
    Report,
    RunState,
)
from protocol.port import BusPort, PendingQuery

__all__ = [
    "RESEND_AFTER_S",
    "AgentRecord",
    "CoordinatorConfig",
    "ExplorationCoordinator",
    "IterationInfo",
    "RunResult",
]

log = logging.getLogger(__name__)

#: An order unanswered this long while its agent says "ready" is sent again.
RESEND_AFTER_S: Final = 0.5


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
        #: Keeps its planning grids from one iteration to the next (config.exploration.planner
        #: for the floor, an air planner for MAVs).
        self.planner = TeamPlanner(geometry, config.exploration, config.team)
        #: The MAVs' states and UGVs (Dewan et al. 2013 §III-C.2).
        self.team = MavTeam()
        self.progress = progress
        self.loop = OwnerLoop(
            bus,
            name="coordinator",
            rejects=(ProtocolError, CoordinatorError, GridMapError),
            clock=clock,
        )
        self.clock = clock
        #: Every agent's map, fused; ``_sent`` is the map as broadcast, which plans are made on.
        self.fusion = LayeredReplica(geometry, ("floor", "elevated"))
        self._sent = MapWriter(keys.COORD_ID, config.epoch, geometry)
        #: The elevated layer as broadcast (MAVs' depth and sonar, Dewan et al. 2013 §III-B).
        self._sent_elevated = MapWriter(keys.COORD_ID, config.epoch, geometry, layer="elevated")
        self.admission = Admission(
            status_key=keys.coord_key(config.fleet, "status"),
            world_id=config.world_id,
            presence=self.loop.presence,
            fusion=self.fusion,
            send=self._put_control,
            on_record=self._declare_agent,
        )
        self.agents: dict[str, AgentRecord] = self.admission.records
        self.maps = MapUpkeep(
            loop=self.loop,
            fusion=self.fusion,
            fleet=config.fleet,
            wait_s=config.map_wait_s,
            alive=self._alive,
            resync_due=self.admission.resync_due,
        )
        self.rejected = self.loop.rejected
        self._reports: dict[str, Report] = {}
        self._iteration = 0
        self._state: RunState = "waiting"
        self._blacklist: list[tuple[float, float]] = []
        self._mav_blacklist: list[tuple[float, float]] = []
        #: Each agent's frontier goal this iteration, and its layer (for the blacklists).
        self._assigned_goal: dict[str, tuple[float, float]] = {}
        self._goal_layer: dict[str, str] = {}
        #: The allocator's own times per iteration (model build and solve, for the IP).
        self.build_times_s: list[float] = []
        self.solve_times_s: list[float] = []
        #: This iteration's orders, with when each was last sent (re-sent while unanswered).
        self._orders: dict[str, tuple[Assignment, float]] = {}
        self._finishing = False
        #: This iteration's longest drive, and the mission time after each iteration.
        self._drive_s = 0.0
        self._mission_s: list[float] = [0.0]
        self._newly_free: list[npt.NDArray[np.uint32]] = []
        fleet = config.fleet
        self._k_map = keys.coord_key(fleet, "map")
        self._k_elevated = keys.coord_key(fleet, "elevated")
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
        self.loop.serve(keys.coord_key(fleet, "elevated/snapshot"), self._answer_elevated)
        self.loop.serve(self._k_status, self._answer_status)
        self.bus.publisher(self._k_map, "map")
        self.bus.publisher(self._k_elevated, "map")
        self.bus.publisher(self._k_status, "control")
        self.bus.declare_token(keys.alive_key(fleet, "coordinator", keys.COORD_ID, self.bus.zid))

    def _put_control(self, key: str, payload: bytes) -> None:
        self.bus.put(key, payload, "control")

    def _declare_agent(self, agent_id: str) -> None:
        # Before the first order: declared when the agent appears, not at the first put.
        self.bus.publisher(keys.agent_key(self.config.fleet, agent_id, "assign"), "control")

    def _record(self, agent_id: str) -> AgentRecord:
        return self.admission.record(agent_id)

    def _alive(self, agent_id: str) -> bool:
        return self.admission.alive(agent_id)

    def _sender(self, key: str, agent_id: str) -> None:
        if keys.parse_agent_key(key).agent_id != agent_id:
            raise ProtocolError(f"message from {agent_id!r} published on {key!r}")

    def _dropped(self, agent_id: str) -> None:
        record = self._record(agent_id)
        record.ready = False
        if record.epoch < 0:
            return  # never admitted (refused, or gone before its status came)
        record.drops += 1
        goal = self._assigned_goal.pop(agent_id, None)
        if not self._finishing:
            log.info("agent %s left; its goal %s returns to the pool", agent_id, goal)

    def _take_delta(self, key: str, payload: bytes) -> None:
        delta = codec.decode(payload, MapDelta)
        self._sender(key, delta.agent_id)
        self.admission.take_delta(delta)

    def _take_status(self, key: str, payload: bytes) -> None:
        status = codec.decode(payload, AgentStatus)
        self._sender(key, status.agent_id)
        record = self.admission.take_status(status)
        if record is None or not record.ready:
            return
        self._resend(record, status)

    def _resend(self, record: AgentRecord, status: AgentStatus) -> None:
        """Send an order again whose report is missing while its agent says "ready"."""
        order = self._orders.get(record.agent_id)
        if order is None or record.agent_id in self._reports or status.state != "ready":
            return
        assignment, sent_at = order
        now = self.clock()
        if status.last_iteration >= assignment.iteration or now - sent_at < RESEND_AFTER_S:
            return
        log.info(
            "re-sending the order of iteration %d to %s", assignment.iteration, status.agent_id
        )
        self._orders[record.agent_id] = (assignment, now)
        key = keys.agent_key(self.config.fleet, record.agent_id, "assign")
        self.bus.put(key, codec.encode(assignment), "control")

    def _take_report(self, key: str, payload: bytes) -> None:
        report = codec.decode(payload, Report)
        self._sender(key, report.agent_id)
        record = self.agents.get(report.agent_id)
        if record is None or report.epoch != record.epoch:
            return
        drive_s = record.take_report(report)
        if drive_s is None:
            return  # a copy of a report already counted
        if report.iteration != self._iteration or report.agent_id in self._reports:
            return  # late (after its iteration ended): counted in distance and path only
        self._reports[report.agent_id] = report
        self._drive_s = max(self._drive_s, drive_s)
        if report.outcome in ("reached", "unreachable"):
            goal = self._assigned_goal.get(report.agent_id)
            if goal is not None:
                # A goal reached or found unreachable that is still a frontier next time
                # cannot be resolved by going there again (explore_lite blacklists it too).
                if self._goal_layer.get(report.agent_id) == "elevated":
                    self._mav_blacklist.append(goal)
                else:
                    self._blacklist.append(goal)

    def _answer_snapshot(self, request: PendingQuery) -> bytes | None:
        # The map as last broadcast, so that an agent that resyncs plans on exactly the map
        # the coordinator planned on; nothing before the first broadcast (which is one).
        snap = self._sent.snapshot()
        return None if snap is None else codec.encode(snap)

    def _answer_elevated(self, request: PendingQuery) -> bytes | None:
        snap = self._sent_elevated.snapshot()
        return None if snap is None else codec.encode(snap)

    def _answer_status(self, request: PendingQuery) -> bytes | None:
        return codec.encode(self._status(self._state))

    # -- the run --------------------------------------------------------------------------

    def _live(self) -> list[AgentRecord]:
        return sorted(
            (r for r in self.agents.values() if self._alive(r.agent_id) and r.ready),
            key=lambda r: r.agent_id,
        )

    def _reported(self, waiting: set[str]) -> bool:
        return all(a in self._reports or not self._alive(a) for a in waiting)

    def _wait_for_fleet(self, stopped: Callable[[], bool]) -> None:
        expected = self.config.expected_agents
        log.info(
            "waiting up to %.0f s for %d agent(s) to join", self.config.join_timeout_s, expected
        )
        joined = self.loop.pump(
            lambda: (
                len(self._live()) >= expected
                or self.admission.hopeless(len(self._live()), expected)
                or stopped()
            ),
            self.config.join_timeout_s,
        )
        if stopped():
            return
        refusals = self.admission.refusals()
        if refusals and len(self._live()) < expected:
            raise CoordinatorError(
                f"only {len(self._live())} of {expected} agents joined; refused: "
                + "; ".join(r.detail for r in refusals)
            )
        if not joined:
            raise CoordinatorError(
                f"only {len(self._live())} of {expected} agents joined within "
                f"{self.config.join_timeout_s} s"
            )
        live = self._live()
        self.maps.await_maps(
            {r.agent_id: (r.epoch, max(r.last_map_seq, 0)) for r in live}, joining=True
        )
        last = max(r.last_iteration for r in live)
        if last >= self._iteration:
            log.warning(
                "the agents executed up to iteration %d under an earlier coordinator: "
                "continuing the run after it, on the map rebuilt from their snapshots",
                last,
            )
            self._iteration = last + 1

    def _workable(self) -> list[AgentRecord]:
        """The live agents, or none when only MAVs are left: a MAV follows a UGV and flies
        only where a UGV sees it (Dewan et al. 2013 §III-C), so without a UGV nothing moves."""
        robots = self._live()
        return robots if any(r.kind != "mav" for r in robots) else []

    def _await_return(self, stopped: Callable[[], bool]) -> list[AgentRecord]:
        """No live agent (or no UGV): wait up to ``partition_timeout_s`` for one to come back."""
        timeout = self.config.partition_timeout_s
        what = "agent" if not self._live() else "UGV (MAVs cannot work alone)"
        log.warning("no live %s: waiting up to %.0f s for agents to come back", what, timeout)
        started = self.clock()
        self.loop.pump(lambda: bool(self._workable()) or stopped(), timeout)
        robots = self._workable()
        if robots:
            log.warning(
                "%s back after %.1f s: resuming",
                ", ".join(r.agent_id for r in robots),
                self.clock() - started,
            )
        elif not stopped():
            log.warning("no agent came back within %.0f s: stopping", timeout)
        return robots

    def _elevated_work_without_mavs(self, cells: npt.NDArray[np.int8]) -> int:
        """MAV goals left while every admitted MAV is gone (0 if a MAV is here, none was
        ever admitted, or the elevated layer is done): the floor being done does not make
        the run complete then (seen: a MAV paused past its lease, the run "completed" at
        elevated coverage 0.12)."""
        records = [r for r in self.agents.values() if r.kind == "mav" and r.epoch >= 0]
        if not records or any(self._alive(r.agent_id) and r.ready for r in records):
            return 0
        return self.planner.elevated_work(cells, self._sent_elevated.cells)

    def _await_mav(self, stopped: Callable[[], bool]) -> bool:
        """Wait up to ``partition_timeout_s`` for a MAV to come back; whether one did."""
        timeout = self.config.partition_timeout_s
        log.warning(
            "the floor is done but the elevated layer is not, and no MAV is here: waiting up "
            "to %.0f s for one to come back",
            timeout,
        )

        def back() -> bool:
            return any(r.kind == "mav" for r in self._live())

        if self.loop.pump(lambda: back() or stopped(), timeout) and back():
            log.warning("a MAV is back: resuming")
            return True
        if not stopped():
            log.warning("no MAV came back within %.0f s: ending the run, not completed", timeout)
        return False

    def _broadcast_map(self, *, log_free: bool = True) -> None:
        delta = self._sent.delta(self.fusion.cells)
        self.bus.put(self._k_map, codec.encode(delta), "map")
        elevated = self.fusion.layer("elevated").cells
        if self._sent_elevated.seq >= 0 or bool((elevated != UNKNOWN).any()):
            # Only fleets with MAVs have an elevated layer to share; UGV-only runs send none.
            up = self._sent_elevated.delta(elevated)
            self.bus.put(self._k_elevated, codec.encode(up), "map")
        if log_free:
            # A cell only rises in UNKNOWN < FREE < OCCUPIED: FREE in a delta was UNKNOWN.
            fresh = delta.indices[delta.values == FREE]
            if len(self._newly_free) < len(self._mission_s):
                self._newly_free.append(fresh)
            else:  # the same iteration planned again (a MAV came back): one map state
                self._newly_free[-1] = np.sort(np.concatenate([self._newly_free[-1], fresh]))

    def _status(self, state: RunState) -> CoordStatus:
        return CoordStatus(
            iteration=self._iteration,
            state=state,
            agents=tuple(r.agent_id for r in self._live()),
            epoch=self.config.epoch,
        )

    def _publish_status(self, state: RunState) -> None:
        self._state = state
        self.bus.put(self._k_status, codec.encode(self._status(state)), "control")

    def _assign(
        self, plan: IterationPlan, robots: list[AgentRecord], states: list[RobotState]
    ) -> None:
        self._orders = {}
        cell_of = {r.agent_id: self.planner.cell_of(r) for r in states if r.kind != "mav"}
        orders = self.team.orders(
            plan, states, self.geometry, cell_of, ugv_horizon_m=self.config.team.ugv_horizon_m
        )
        for record in robots:
            order = orders[record.agent_id]
            if order.layer is None:
                self._assigned_goal.pop(record.agent_id, None)
                self._goal_layer.pop(record.agent_id, None)
            else:
                self._assigned_goal[record.agent_id] = order.goal_xy
                self._goal_layer[record.agent_id] = order.layer
            assignment = Assignment(
                iteration=self._iteration,
                agent_id=record.agent_id,
                has_goal=order.has_goal,
                goal_x_m=order.goal_xy[0],
                goal_y_m=order.goal_xy[1],
                expires_s=self.config.report_timeout_s,
                map_seq=self._sent.seq,
                frontier_id=order.frontier_id,
                role=order.role,
                max_distance_m=order.max_distance_m,
                # One point is no path (the robot is at its goal cell): it plans its own.
                path_xy=(
                    order.path_xy
                    if order.has_goal and len(order.path_xy) >= 2
                    else np.zeros((0, 2), dtype=np.float32)
                ),
            )
            self._orders[record.agent_id] = (assignment, self.clock())
            key = keys.agent_key(self.config.fleet, record.agent_id, "assign")
            self.bus.put(key, codec.encode(assignment), "control")
        self.team.advance(plan)

    def _finish(self) -> None:
        """Say "done" until every agent has left (agents exit on it), for a short while.

        Refused processes still here hear their refusal first, so they leave saying why.
        """
        self._finishing = True

        def announce() -> None:
            self.admission.resend_refusals()
            self._publish_status("done")

        self.loop.send_off(announce, self.config.map_wait_s)

    def run(self, stop: threading.Event | None = None) -> RunResult:
        """Run iterations until no reachable frontier is left or ``max_iterations``.

        Raises:
            CoordinatorError: the expected agents did not join in time, or were refused.
        """
        started = self.clock()
        stopped = stop.is_set if stop is not None else (lambda: False)
        self._declare()
        try:
            self._wait_for_fleet(stopped)
        except CoordinatorError:
            self._finish()  # the agents that did join leave instead of waiting for a run
            raise
        first_iteration = self._iteration
        iteration_times: list[float] = []
        allocation_times: list[float] = []
        completed = False
        goals_left = 0
        plan: IterationPlan | None = None
        while self._iteration < self.config.max_iterations and not stopped():
            t0 = self.clock()
            self.loop.drain()
            robots = self._workable()
            if not robots:
                robots = self._await_return(stopped)
                if not robots:
                    break
            self.maps.catch_up(robots)
            self._broadcast_map()
            cells = self._sent.cells
            states = [
                RobotState(agent_id=r.agent_id, kind=r.kind, x_m=r.x_m, y_m=r.y_m) for r in robots
            ]
            t_alloc = self.clock()
            plan = self.planner.plan(
                cells,
                self._sent_elevated.cells,
                states,
                allocator=self.allocator,
                mavs=self.team.pair(states),
                blacklist_xy=self._blacklist,
                mav_blacklist_xy=self._mav_blacklist,
            )
            allocation_times.append(self.clock() - t_alloc)
            self.build_times_s.append(plan.allocation.build_time_s)
            self.solve_times_s.append(plan.allocation.solve_time_s)
            if not plan.any_reachable:
                work = self._elevated_work_without_mavs(cells)
                if not work:
                    completed = True
                    break
                if self._await_mav(stopped):
                    continue  # plan this iteration again, with the MAV back
                goals_left = work
                break
            if not plan.allocation.recall and all(
                g is None or g in plan.watch_goals for g in plan.allocation.goal_of.values()
            ):
                # Goals are reachable but no allotment is feasible (a MAV goal no UGV can
                # watch, Eq. 7): nothing would ever change, so the run is as done as it gets.
                goals_left = int(np.isfinite(plan.problem.costs_m).any(axis=0).sum())
                log.warning(
                    "iteration %d: ending the run, not completed: %d goals are left that no "
                    "allotment can take (a MAV goal that no UGV can watch, Eq. 7)",
                    self._iteration,
                    goals_left,
                )
                break
            self._reports = {}
            self._drive_s = 0.0
            self._publish_status("running")
            self._assign(plan, robots, states)
            waiting = {r.agent_id for r in robots}
            self.loop.pump(functools.partial(self._reported, waiting), self.config.report_timeout_s)
            self._orders = {}
            missing = sorted(a for a in waiting if a not in self._reports and self._alive(a))
            if missing:
                log.warning("iteration %d: no report from %s in time", self._iteration, missing)
            self.maps.await_maps(
                {a: (self.agents[a].epoch, r.last_map_seq) for a, r in self._reports.items()}
            )
            self._mission_s.append(self._mission_s[-1] + self._drive_s)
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
        # The last iteration's reports are in the map (unless the loop broadcast it already).
        self._broadcast_map(log_free=len(self._newly_free) < len(self._mission_s))
        self._finish()
        frontier_cells = (
            np.concatenate([f.cells for f in plan.frontiers])
            if plan is not None and plan.frontiers
            else np.zeros((0, 2), dtype=np.int64)
        )
        return RunResult(
            completed=completed,
            iterations=self._iteration,
            agents=dict(sorted((a, r) for a, r in self.agents.items() if r.epoch >= 0)),
            cells=self.fusion.cells.copy(),
            elevated_cells=self.fusion.layer("elevated").cells.copy(),
            goals_left=goals_left,
            build_times_s=list(self.build_times_s),
            solve_times_s=list(self.solve_times_s),
            geometry=self.geometry,
            iteration_times_s=iteration_times,
            allocation_times_s=allocation_times,
            rejected=self.rejected,
            wall_time_s=self.clock() - started,
            frontier_cells=frontier_cells,
            mission_times_s=list(self._mission_s),
            newly_free=list(self._newly_free),
            first_iteration=first_iteration,
            planning_cell_m=self.planner.planning_cell_m,
        )
