"""The exploration coordinator: fuses maps, tracks presence, allocates, runs iterations.

Sync mode (DESIGN.md "Iteration semantics"): each iteration broadcasts the fused map,
assigns goals, then waits for every live agent's report (with a deadline) and for the map
deltas the reports announce. Agents that vanish (liveliness) are dropped from the wait and
their goals go back to the pool; an agent that comes back (the same process after a hang or
a partition, or a restart with a new epoch) is planned for again as soon as its status
says "ready", and what it mapped before stays in the map.

A coordinator restarted mid-run rebuilds the fused map from the agents' snapshots and
continues after the last iteration they executed; the run state answers queries on the
status key, so an agent that missed a broadcast reads it again. The parts, one module each:
the join handshake (:mod:`~coordinator.services.admission`), the bus endpoints
(:mod:`~coordinator.services.endpoints`), keeping the fused map complete
(:mod:`~coordinator.services.map_upkeep`) and broadcasting it
(:mod:`~coordinator.services.broadcast`), waiting for agents after a partition (DESIGN.md
"Bus", :mod:`~coordinator.services.fleet_wait`), the orders and reports
(:mod:`~coordinator.services.orders`); a run's result is
:mod:`~coordinator.services.run_result`'s (re-exported here, with the configuration).
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from coordinator.allocation import Allocator
from coordinator.errors import CoordinatorError
from coordinator.iteration_plan import IterationPlan, RobotState
from coordinator.services.admission import Admission, AgentRecord
from coordinator.services.authority import PlanningEpochs, TeamsBroadcast
from coordinator.services.broadcast import MapBroadcast
from coordinator.services.config import CoordinatorConfig
from coordinator.services.endpoints import Endpoints
from coordinator.services.fleet_wait import FleetWait
from coordinator.services.map_upkeep import MapUpkeep
from coordinator.services.orders import IterationOrders
from coordinator.services.report_wait import await_reports, missing_text
from coordinator.services.run_result import Ending, IterationInfo, RunResult
from coordinator.services.sender_maps import SenderLayers
from coordinator.services.settings import settings_payload
from coordinator.services.stand_in import StandInRole
from coordinator.services.team import MavTeam
from coordinator.services.team_log import TeamLog, unallottable_goals
from coordinator.team_mode import TeamModePlanner
from coordinator.team_planning import TeamPlanner
from coordinator.teams import TeamAssignment
from gridmap.errors import GridMapError
from gridmap.layered import LayeredReplica
from protocol import codec, keys
from protocol.errors import ProtocolError
from protocol.grid import UNKNOWN, GridGeometry
from protocol.loop import Clock, OwnerLoop
from protocol.messages import CoordStatus, RunState
from protocol.port import BusPort, PendingQuery

__all__ = [
    "AgentRecord",
    "CoordinatorConfig",
    "ExplorationCoordinator",
    "IterationInfo",
    "RunResult",
]

log = logging.getLogger(__name__)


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
        on_teams: Callable[[TeamAssignment], None] | None = None,
        host_gone: threading.Event | None = None,
    ) -> None:
        self.bus = bus
        self.config = config
        self.geometry = geometry
        self.allocator = allocator
        #: Every agent's map, fused; ``broadcast`` has the map as sent, which plans are made on.
        #: In team mode it also keeps each sender's own layers (what a team's planner sees).
        self.fusion = (
            LayeredReplica(geometry, ("floor", "elevated"))
            if config.teams.mode == "off"
            else SenderLayers(geometry, ("floor", "elevated"))
        )
        #: Keeps its planning grids from one iteration to the next (config.exploration.planner
        #: for the floor, an air planner for MAVs); in team mode one such planner per team.
        self.planner: TeamPlanner | TeamModePlanner
        if isinstance(self.fusion, SenderLayers):
            self.planner = TeamModePlanner(
                geometry, config.exploration, config.team, config.teams, self.fusion,
                on_teams=on_teams,
            )  # fmt: skip
        else:
            self.planner = TeamPlanner(geometry, config.exploration, config.team)
        #: The teams of each iteration (team mode).
        self.team_log = TeamLog()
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
        #: Set when this coordinator stands in for the centre (config.stand_in_for).
        self.stand_in = StandInRole.of(config.stand_in_for, config.fleet, host_gone)
        self.broadcast = MapBroadcast(
            bus=bus,
            fleet=config.fleet,
            epoch=config.epoch,
            geometry=geometry,
            fusion=self.fusion,
            sender=config.issuer,
        )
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
        self.waits = FleetWait(
            config=config,
            loop=self.loop,
            admission=self.admission,
            maps=self.maps,
            live=self._live,
            clock=clock,
        )
        self.orders = IterationOrders(bus=bus, fleet=config.fleet, clock=clock)
        #: Planner epochs and the team membership on the bus (issue 11).
        self.teams = TeamsBroadcast(
            bus=bus, fleet=config.fleet, epochs=PlanningEpochs(), issuer=config.issuer
        )
        self.endpoints = Endpoints(
            bus=bus,
            loop=self.loop,
            fleet=config.fleet,
            admission=self.admission,
            orders=self.orders,
            broadcast=self.broadcast,
            iteration=lambda: self._iteration,
            answer_status=self._answer_status,
            finishing=lambda: self._finishing,
            teams=self.teams,
            ident=config.issuer,
            settings=settings_payload(config, allocator.name),
        )
        self.rejected = self.loop.rejected
        self._iteration = 0
        self._state: RunState = "waiting"
        #: The allocator's own times per iteration (model build and solve, for the IP).
        self.build_times_s: list[float] = []
        self.solve_times_s: list[float] = []
        self._finishing = False
        #: The mission time after each iteration (its longest drive added).
        self._mission_s: list[float] = [0.0]
        self._k_status = keys.coord_key(config.fleet, "status")
        #: How the run ended and why, as the "done" status says it.
        self._ending = Ending()

    # -- wiring ---------------------------------------------------------------------------

    def _declare(self) -> None:
        if self.stand_in is not None:
            self.stand_in.watch(self.loop)
        self.endpoints.declare()

    def _put_control(self, key: str, payload: bytes) -> None:
        self.bus.put(key, payload, "control")

    def _declare_agent(self, agent_id: str) -> None:
        # Before the first order: declared when the agent appears, not at the first put.
        self.bus.publisher(keys.agent_key(self.config.fleet, agent_id, "assign"), "control")

    def _alive(self, agent_id: str) -> bool:
        return self.admission.alive(agent_id)

    def _answer_status(self, request: PendingQuery) -> bytes | None:
        return codec.encode(self._status(self._state))

    # -- the run --------------------------------------------------------------------------

    def _live(self) -> list[AgentRecord]:
        return sorted(
            (r for r in self.agents.values() if self._alive(r.agent_id) and r.ready),
            key=lambda r: r.agent_id,
        )

    def _reported(self, waiting: set[str]) -> bool:
        # A stand-in that handed back waits for nothing more (its team is the centre's now).
        handed_back = self.stand_in is not None and self.stand_in.handed_back()
        return handed_back or self.orders.reported(waiting, self._alive)

    def _wait_for_fleet(self, stopped: Callable[[], bool]) -> None:
        self._iteration = self.waits.join(stopped, self._iteration)

    def _await_return(self, stopped: Callable[[], bool]) -> list[AgentRecord]:
        return self.waits.await_return(stopped)

    def _elevated_work_without_mavs(self, cells: npt.NDArray[np.int8]) -> int:
        """MAV goals left while every admitted MAV is gone (0 if a MAV is here, none was
        ever admitted, or the elevated layer is done): the floor being done does not make
        the run complete then (seen: a MAV paused past its lease, the run "completed" at
        elevated coverage 0.12)."""
        if not self.waits.mavs_gone():
            return 0
        return self.planner.elevated_work(cells, self.broadcast.elevated.cells)

    def _broadcast_map(self, *, log_free: bool = True) -> None:
        self.broadcast.send(log_free=log_free, map_states=len(self._mission_s))

    def _status(self, state: RunState) -> CoordStatus:
        ending = self._ending if state == "done" else Ending()
        return CoordStatus(
            iteration=self._iteration,
            state=state,
            agents=tuple(r.agent_id for r in self._live()),
            epoch=self.config.epoch,
            outcome=ending.outcome,
            reason=ending.reason,
        )

    def _publish_status(self, state: RunState) -> None:
        self._state = state
        self.bus.put(self._k_status, codec.encode(self._status(state)), "control")

    def _assign(
        self, plan: IterationPlan, robots: list[AgentRecord], states: list[RobotState]
    ) -> None:
        cell_of = {r.agent_id: self.planner.cell_of(r) for r in states if r.kind != "mav"}
        orders = self.team.orders(
            plan, states, self.geometry, cell_of, ugv_horizon_m=self.config.team.ugv_horizon_m
        )
        teams = self.planner.assignment if isinstance(self.planner, TeamModePlanner) else None
        kinds = {r.agent_id: r.kind for r in states}
        issuer_of, epoch = self.teams.authorise(self._iteration, teams, kinds)
        self.orders.send(
            self._iteration,
            [r.agent_id for r in robots],
            orders,
            expires_s=self.config.report_timeout_s,
            map_seq=self.broadcast.floor.seq,
            issuer_of=issuer_of,
            epoch=epoch,
        )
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
        if self.stand_in is not None:
            stopped = self.stand_in.stopped(stopped)
        self._declare()
        try:
            self._wait_for_fleet(stopped)
        except CoordinatorError as exc:
            self._ending = Ending.error(exc)
            if self.stand_in is None:  # a stand-in's team waits for the centre instead
                self._finish()  # the agents that did join leave instead of waiting for a run
            raise
        first_iteration = self._iteration
        iteration_times: list[float] = []
        allocation_times: list[float] = []
        goals_left = 0
        plan: IterationPlan | None = None
        self._ending = Ending.capped(self.config.max_iterations)
        while self._iteration < self.config.max_iterations and not stopped():
            t0 = self.clock()
            self.loop.drain()
            robots = self.waits.workable()
            if not robots:
                robots = self._await_return(stopped)
                if not robots:
                    self._ending = Ending.no_agents()
                    break
            self.maps.catch_up(robots)
            self._broadcast_map()
            cells = self.broadcast.floor.cells
            states = [
                RobotState(agent_id=r.agent_id, kind=r.kind, x_m=r.x_m, y_m=r.y_m) for r in robots
            ]
            t_alloc = self.clock()
            plan = self.planner.plan(
                cells,
                self.broadcast.elevated.cells,
                states,
                allocator=self.allocator,
                mavs=self.team.pair(states),
                blacklist_xy=self.orders.blacklist,
                mav_blacklist_xy=self.orders.mav_blacklist,
            )
            allocation_times.append(self.clock() - t_alloc)
            self.team_log.note(self.planner, states, self._iteration)
            self.build_times_s.append(plan.allocation.build_time_s)
            self.solve_times_s.append(plan.allocation.solve_time_s)
            if not plan.any_reachable:
                work = self._elevated_work_without_mavs(cells)
                wait_s = self.config.partition_timeout_s
                if not work and self.stand_in and self.stand_in.waited(self.loop.pump, wait_s):
                    break  # a stand-in hands back: the centre plans the rest
                if not work and self.stand_in is None and self.waits.await_absent(stopped):
                    continue  # an agent that was cut off is back, with its map
                if not work:
                    self._ending = Ending.completed()
                    break
                if self.waits.await_mav(stopped):
                    continue  # plan this iteration again, with the MAV back
                goals_left = work
                self._ending = Ending.no_mavs(work)
                break
            goals_left = unallottable_goals(plan)
            if goals_left:
                log.warning(
                    "iteration %d: ending the run, not completed: %d goals are left that no "
                    "allotment can take (a MAV goal that no UGV can watch, Eq. 7)",
                    self._iteration,
                    goals_left,
                )
                self._ending = Ending.unallottable(goals_left)
                break
            self.orders.begin()
            self._publish_status("running")
            self._assign(plan, robots, states)
            waiting = {r.agent_id for r in robots}
            await_reports(
                self.loop.pump,
                functools.partial(self._reported, waiting),
                lambda: len(self.orders.reports),
                self.clock,
                timeout_s=self.config.report_timeout_s,
            )
            self.orders.sent = {}
            reports = self.orders.reports
            missing = [a for a in waiting if a not in reports and self._alive(a)]
            if missing and not (self.stand_in is not None and self.stand_in.handed_back()):
                log.warning(
                    "iteration %d: no report in time from %s",
                    self._iteration,
                    missing_text(missing),
                )
            self.maps.await_maps(
                {a: (self.agents[a].epoch, r.last_map_seq) for a, r in reports.items()}
            )
            self._mission_s.append(self._mission_s[-1] + self.orders.drive_s)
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
        completed = self._ending.outcome == "completed"
        if stopped() and not completed:  # a signal, or a stand-in that handed back
            self._ending = self.stand_in.ending() if self.stand_in else Ending.signal()
        self._reconcile()
        # The last iteration's reports are in the map (unless the loop broadcast it already).
        self._broadcast_map(log_free=len(self.broadcast.newly_free) < len(self._mission_s))
        if self.stand_in is None or completed:
            self._finish()  # a stand-in's team goes back to the centre without a word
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
            newly_free=list(self.broadcast.newly_free),
            first_iteration=first_iteration,
            planning_cell_m=self.planner.planning_cell_m,
            teams=list(self.team_log.history),
            team_of=TeamLog.final(self.planner),
            stopped=self._ending.stopped,
        )

    def _reconcile(self) -> None:
        """Fetch what the live agents announced and the map lacks (deltas lost at the end)."""
        for _ in range(3):
            behind = [
                r
                for r in self._live()
                if self.fusion.fused_through(r.agent_id, r.epoch) < r.last_map_seq
            ]
            if not behind:
                return
            self.maps.catch_up(behind)
