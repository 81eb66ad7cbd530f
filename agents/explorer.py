"""The exploring agent: a UGV or MAV (its ``kind`` is config) that maps with a range sensor.

Per iteration (DESIGN.md "Iteration semantics") the agent takes its assignment, waits until
its replica of the coordinator's map has the broadcast the plan was made on, plans a path
for its radius, drives it for at most ``horizon_m`` sensing every ``sense_step_m``,
publishes the cells it observed as one map delta and reports. Everything arrives through
the owner loop (:class:`~protocol.loop.OwnerLoop`); handlers only decode and record, the
drive happens in :meth:`ExplorerAgent._tick`.

An order is executed once: a coordinator re-sends an order whose report it misses while
the agent says "ready" (the first copy may have been put before the agent's subscriber was
known, e.g. right after a reconnect), and the copy of an order already executed or pending
is ignored. When the coordinator goes, the order not yet started is dropped (hold
position); the map and the odometry stay, so a coordinator that comes back, or a new one,
rebuilds its map from this agent's snapshot and continues after its last iteration.

A kind of explorer that maps another layer or flies (:class:`agents.mav.MavAgent`) changes
the hooks: :attr:`ExplorerAgent.layer` (what its deltas are of), :meth:`_plan_window` (the
grid its paths are checked and planned on, read only where a check needs it),
:meth:`_after_wait` (what it does once the plan's map is in), :meth:`_check_assignment` and
:meth:`_executed`.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from typing import ClassVar

import numpy as np
import numpy.typing as npt

from agents.backend import PathPlanner, RangeSensor, VehicleBackend, VehiclePose
from agents.base import AgentConfig, VehicleAgent
from gridmap.paths import path_blocked_in
from gridmap.replica import MapReplica, MapWriter
from protocol import codec, keys
from protocol.errors import BusError, ProtocolError
from protocol.grid import UNKNOWN
from protocol.loop import Clock
from protocol.messages import Assignment, Layer, MapDelta, Outcome, Pose, Report
from protocol.port import BusPort, PendingQuery

log = logging.getLogger(__name__)


class ExplorerAgent(VehicleAgent):
    """A vehicle that maps the floor with a range sensor and follows assignments."""

    #: The map layer this agent's deltas are of (one stream per agent process).
    layer: ClassVar[Layer] = "floor"

    def __init__(
        self,
        bus: BusPort,
        config: AgentConfig,
        *,
        vehicle: VehicleBackend,
        sensor: RangeSensor,
        planner: PathPlanner,
        clock: Clock = time.monotonic,
    ) -> None:
        super().__init__(bus, config, vehicle=vehicle, clock=clock)
        self.sensor = sensor
        self.planner = planner
        self.geometry = sensor.geometry
        #: What this agent observed; ``_writer`` numbers it into deltas and snapshots.
        self._own = np.full(self.geometry.size, UNKNOWN, dtype=np.int8)
        self._writer = MapWriter(config.agent_id, config.epoch, self.geometry, layer=self.layer)
        #: The coordinator's broadcasts; a gap is repaired by fetching its snapshot at once.
        self.coord_map = MapReplica(self.geometry, gaps="resync")
        self._pending: Assignment | None = None
        self._pending_since = 0.0
        #: (iteration, planner epoch) of the last order executed: the centre and a stand-in
        #: number iterations apart, so an iteration alone does not tell a copy.
        self._last_executed = (-1, -1)
        #: The encoded report of the last executed order (sent again when asked).
        self._last_report: bytes | None = None
        self._k_map = self.key("map")
        self._k_report = self.key("report")
        self._k_pose = self.key("pose")
        self._k_coord_snapshot = keys.coord_key(config.fleet, "map/snapshot")

    # -- wiring ---------------------------------------------------------------------------

    def _wire(self) -> None:
        fleet, me = self.config.fleet, self.config.agent_id
        self.loop.subscribe(self.key("assign"), self._take_assignment)
        self.loop.subscribe(keys.coord_key(fleet, "map"), self._take_coord_map)
        self.loop.serve(keys.agent_resync_key(fleet, me), self._answer_resync)
        self.bus.publisher(self._k_map, "map")
        self.bus.publisher(self._k_report, "control")
        self.bus.publisher(self._k_pose, "pose")

    def _start(self) -> None:
        self._fetch_coord_snapshot()
        start = self.vehicle.pose()
        self._sense([start])
        self._publish_delta(start.t_s)

    def _last_map_seq(self) -> int:
        return self._writer.seq

    def _last_iteration(self) -> int:
        return self._last_executed[0]

    def _busy(self) -> bool:
        return self._pending is not None

    def _hold(self, issuer: str | None = None) -> None:
        if self._pending is not None and issuer not in (None, self._pending.issuer):
            return  # another planner's order: still valid
        if self._pending is not None:
            log.info(
                "%s: dropping the order of iteration %d (its coordinator is gone)",
                self.config.agent_id,
                self._pending.iteration,
            )
        self._pending = None

    # -- handlers -------------------------------------------------------------------------

    def _take_assignment(self, key: str, payload: bytes) -> None:
        assignment = codec.decode(payload, Assignment)
        if assignment.agent_id != self.config.agent_id:
            raise ProtocolError(f"assignment for {assignment.agent_id} on my key")
        self._check_assignment(assignment)
        self.authority.admit(assignment)  # a stale planner's order is rejected (issue 11)
        pending = self._pending
        if (assignment.iteration, assignment.epoch) == self._last_executed:
            # The coordinator sends an executed order again when it has no report of it: the
            # report was lost on the way (a dropout), so it goes out once more.
            if self._last_report is not None:
                self.bus.put(self._k_report, self._last_report, "control")
            return
        if pending is not None and pending.iteration == assignment.iteration:
            return  # a re-sent copy of the order pending
        self.worked()
        self._pending = assignment
        self._pending_since = self.loop.clock()

    def _take_coord_map(self, key: str, payload: bytes) -> None:
        self._join_coord_map(codec.decode(payload, MapDelta))

    def _answer_resync(self, request: PendingQuery) -> bytes | None:
        snap = self._writer.snapshot()  # before the first delta there is nothing to resync
        return None if snap is None else codec.encode(snap)

    # -- the coordinator's map ------------------------------------------------------------

    def _join_coord_map(self, delta: MapDelta) -> None:
        """Join a broadcast (or snapshot) of the coordinator's map into the replica."""
        self._check_coord_sender(delta)
        if self.coord_map.offer(delta) == "gap":
            self._fetch_coord_snapshot()  # a new coordinator, or a broadcast was lost

    def _check_coord_sender(self, delta: MapDelta) -> None:
        """Raise ProtocolError unless a coordinator sent ``delta``: the centre, or a stand-in
        whose token is here (it broadcasts under its host's id: :mod:`agents.stand_in`)."""
        sender = delta.agent_id
        if sender != keys.COORD_ID and not self.loop.presence.alive(sender):
            raise ProtocolError(f"a map from {sender!r} on the coordinator's key")

    def _coord_seq(self, issuer: str = keys.COORD_ID) -> int:
        """How far the broadcasts of the coordinator behind ``issuer`` are joined: a
        stand-in's (it broadcasts under its host's id, and its token is that id's), else the
        centre's (which also issues each team's orders in its leader's name in one process)."""
        stand_in = issuer != keys.COORD_ID and self.loop.presence.alive(issuer)
        return self.coord_map.fused_through(issuer if stand_in else keys.COORD_ID)

    def _fetch_coord_snapshot(self) -> None:
        self._fetch_snapshot(self._k_coord_snapshot, self._join_coord_map)

    def _fetch_snapshot(self, key: str, join: Callable[[MapDelta], None]) -> None:
        """Query a snapshot of one of the coordinator's maps and ``join`` what answers."""
        try:
            replies = self.bus.query(key, timeout_s=self.config.query_timeout_s)
        except BusError as exc:  # a query during a link outage fails: retried on next need
            log.info("%s: coordinator snapshot query failed: %s", self.config.agent_id, exc)
            return
        for payload in replies:
            try:
                snap = codec.decode(payload, MapDelta)
                if not snap.snapshot:
                    raise ProtocolError("the coordinator answered a snapshot query with a delta")
                join(snap)
            except self.loop.rejects as exc:
                self.loop.reject(exc, key)

    # -- an iteration ---------------------------------------------------------------------

    def _tick(self) -> None:
        assignment = self._pending
        if assignment is None:
            return
        planned = self._planned_path(assignment)
        if planned is not None:  # the coordinator's path, clear on this agent's map: go now
            self._pending = None
            self._execute(assignment, planned)
            return
        if not self._has_plan_map(assignment):
            return
        self._pending = None
        self._execute(assignment, self._after_wait(assignment))

    def _has_plan_map(self, assignment: Assignment) -> bool:
        """Whether the replica holds the broadcast the plan was made on (after waiting up to
        ``map_wait_s``, the coordinator's snapshot is fetched once per wait)."""
        if assignment.map_seq > self._coord_seq(assignment.issuer):
            if self.loop.clock() - self._pending_since < self.config.map_wait_s:
                return False
            self._fetch_coord_snapshot()
            self._pending_since = self.loop.clock()
            if assignment.map_seq > self._coord_seq(assignment.issuer):
                return False
        return True

    def _planned_path(self, assignment: Assignment) -> list[tuple[float, float]] | None:
        """The coordinator's path from where this vehicle stands, unless this agent's map
        blocks it for its radius (then None: the agent waits for the plan's map and plans).

        The agent's map (the coordinator's broadcasts joined with its own cells) never knows
        more than the fused map the path was planned on, so a path the coordinator found
        clear for this radius is clear here too and the agent sets off without waiting for
        the broadcast: the waiting, and the re-planning, are for a path it cannot drive.
        """
        if not assignment.has_goal or assignment.path_xy.shape[0] < 2:
            return None
        pose = self.vehicle.pose()
        polyline = [(pose.x_m, pose.y_m), *((float(x), float(y)) for x, y in assignment.path_xy)]
        radius_m = self.planner.robot_radius_m
        if path_blocked_in(self._plan_window, self.geometry, polyline, radius_m):
            log.info(
                "%s: the coordinator's path of iteration %d is blocked on my map: re-planning",
                self.config.agent_id,
                assignment.iteration,
            )
            return None
        return polyline

    def _plan_map(self) -> npt.NDArray[np.int8]:
        """The grid paths are checked and planned on (all of :meth:`_plan_window`)."""
        return self._plan_window(slice(None), slice(None))

    def _plan_window(self, rows: slice, cols: slice) -> npt.NDArray[np.int8]:
        """The plan map's cells ``[rows, cols]``: the coordinator's map joined with own.

        A path check reads only the box around the path (:func:`gridmap.paths.path_blocked_in`),
        so the join is made there, not on the whole grid.
        """
        return np.maximum(self.coord_map.cells[rows, cols], self.own_cells[rows, cols])

    def _after_wait(self, assignment: Assignment) -> list[tuple[float, float]] | None:
        """The path to drive once the plan's map is in; None: plan one (the UGV's way)."""
        return None

    def _check_assignment(self, assignment: Assignment) -> None:
        """Raise ProtocolError for an order this kind of agent cannot take (on the wire)."""

    def _executed(self, assignment: Assignment, outcome: Outcome) -> None:
        """Called once an order was carried out and reported."""

    def _altitude_m(self) -> float:
        """The height above the floor the vehicle's poses are at (0: a ground vehicle)."""
        return 0.0

    def _execute(
        self, assignment: Assignment, planned: list[tuple[float, float]] | None = None
    ) -> None:
        start = self.vehicle.pose()
        poses: list[VehiclePose] = []
        outcome: Outcome = "idle"
        if assignment.has_goal:
            path = planned
            if path is None:
                path = self.planner.plan(
                    self._plan_map(),
                    self.geometry,
                    (start.x_m, start.y_m),
                    (assignment.goal_x_m, assignment.goal_y_m),
                )
            if path is None:
                outcome = "unreachable"
            else:
                poses = self.vehicle.move_along(
                    path, max_distance_m=assignment.max_distance_m or self.config.horizon_m
                )
                self._sense(self._sense_points(poses))
                end = poses[-1] if poses else start
                reached = math.dist((end.x_m, end.y_m), path[-1]) < 1e-6
                outcome = "reached" if reached else "horizon"
        end = self.vehicle.pose()
        travelled = poses[-1].travelled_m if poses else 0.0
        self.stats.distance_m += travelled
        self.stats.iterations += 1
        self._last_executed = (assignment.iteration, assignment.epoch)
        self.worked()  # idle from now on
        self._publish_delta(end.t_s)
        pose = Pose(
            agent_id=self.config.agent_id,
            stamp_s=end.t_s,
            x_m=end.x_m,
            y_m=end.y_m,
            z_m=self._altitude_m(),
            yaw_rad=end.yaw_rad,
        )
        self.bus.put(self._k_pose, codec.encode(pose), "pose")
        path_xy = np.array([(p.x_m, p.y_m) for p in [start, *poses]], dtype=np.float32)
        self.drove(path_xy)
        report = Report(
            iteration=assignment.iteration,
            agent_id=self.config.agent_id,
            epoch=self.config.epoch,
            outcome=outcome,
            distance_m=travelled,
            total_distance_m=self.stats.distance_m,
            last_map_seq=self._writer.seq,
            x_m=end.x_m,
            y_m=end.y_m,
            yaw_rad=end.yaw_rad,
            stamp_s=end.t_s,
            path_xy=path_xy,
        )
        self._last_report = codec.encode(report)
        self.bus.put(self._k_report, self._last_report, "control")
        self._executed(assignment, outcome)

    def _sense_points(self, poses: list[VehiclePose]) -> list[VehiclePose]:
        """Poses every ``sense_step_m`` along the drive, the last one always included."""
        chosen: list[VehiclePose] = []
        next_at = 0.0
        for pose in poses:
            if pose.travelled_m + 1e-9 >= next_at:
                chosen.append(pose)
                next_at = pose.travelled_m + self.config.sense_step_m
        if poses and (not chosen or chosen[-1] is not poses[-1]):
            chosen.append(poses[-1])
        return chosen

    def _sense(self, poses: list[VehiclePose]) -> None:
        for pose in poses:
            idx, values = self.sensor.observe(pose.x_m, pose.y_m, pose.yaw_rad)
            self._own[idx] = np.maximum(self._own[idx], values)

    @property
    def own_cells(self) -> npt.NDArray[np.int8]:
        """A read-only (height, width) view of what this agent observed."""
        view = self._own.reshape(self.geometry.height, self.geometry.width).view()
        view.flags.writeable = False
        return view

    def _publish_delta(self, stamp_s: float) -> None:
        delta = self._writer.delta(self._own, stamp_s)
        self.bus.put(self._k_map, codec.encode(delta), "map")
        self.stats.deltas_sent += 1
