"""The derived visual channels: what a Foxglove user sees of a fleet, from its bus messages.

:class:`FleetView` takes every raw bus message (key, payload, receive time) and logs
Foxglove well-known messages on a :class:`foxglove.Context`'s channels: the merged
occupancy grid of each layer, vehicle markers and poses, driven and planned paths,
assignments (agent-to-goal lines), the merged map's frontier cells, watchman routes with
their viewpoints, the paths inspection robots report, and the run state. The merged grid
is the join of every map delta seen on the bus (the agents' and the coordinator's
broadcasts) in a :class:`gridmap.replica.MapReplica` per layer, so it is the coordinator's
fused map however the messages interleave.

Bad payloads are counted by error class in :attr:`FleetView.rejected` and never stop a
recording (STYLE.md "Errors"). A delta that arrives after a gap in its sender's numbering
(its predecessors were published before the recorder subscribed) is reported to
``on_gap`` once per sender and epoch, so the recorder can fetch the sender's snapshot.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final

import foxglove
import numpy as np
import numpy.typing as npt
from foxglove.channels import GridChannel, PoseInFrameChannel, SceneUpdateChannel
from foxglove.messages import SceneUpdate

from gridmap.errors import GridMapError
from gridmap.replica import MapReplica
from protocol import codec
from protocol.errors import ProtocolError
from protocol.grid import GridGeometry
from protocol.keys import COORD_ID
from protocol.messages import (
    AgentStatus,
    Assignment,
    CoordStatus,
    InspectionReport,
    Layer,
    MapDelta,
    Message,
    Pose,
    Report,
    Route,
)
from recording import scene, topics

__all__ = ["GRID_PERIOD_S", "FleetView", "GapHandler"]

log = logging.getLogger(__name__)

#: Shortest wall time between two grids of one layer from agents' deltas (a grid is 2 bytes
#: a cell); a coordinator broadcast (one per iteration) always publishes the grid, and the
#: frontier cells with it (they cost more to draw than the grid: an entity point per cell).
GRID_PERIOD_S: Final = 1.0
#: Called with (fleet, agent id) when an agent's deltas show a gap.
GapHandler = Callable[[str, str], None]

_RUN_SCHEMA: Final = {
    "type": "object",
    "title": "tandem.RunState",
    "properties": {
        "iteration": {"type": "integer"},
        "state": {"type": "string"},
        "agents": {"type": "array", "items": {"type": "string"}},
        "epoch": {"type": "integer"},
    },
}
_PRESENCE_SCHEMA: Final = {
    "type": "object",
    "title": "tandem.Presence",
    "properties": {"event": {"type": "string"}, "key": {"type": "string"}},
}


@dataclass(slots=True)
class _Where:
    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float
    frame: str


class FleetView:
    """Derives the visual channels from raw bus messages (one owner thread calls it).

    Args:
        context: the foxglove Context whose sinks (an MCAP file, a live server) get them.
        on_gap: told when an agent's map deltas show a gap (see the module docstring).
        grid_period_s: shortest time between two grids of a layer from agents' deltas.
    """

    def __init__(
        self,
        context: foxglove.Context,
        *,
        on_gap: GapHandler | None = None,
        grid_period_s: float = GRID_PERIOD_S,
    ) -> None:
        self.context = context
        self.on_gap = on_gap
        self.grid_period_ns = int(grid_period_s * 1e9)
        self.rejected: Counter[str] = Counter()
        self.maps: dict[Layer, MapReplica] = {}
        self._grid_channels: dict[Layer, GridChannel] = {}
        self._dirty: dict[Layer, bool] = {}
        self._grid_ns: dict[Layer, int] = {}
        self._where: dict[str, _Where] = {}
        self._pose_channels: dict[str, PoseInFrameChannel] = {}
        self._gaps: set[tuple[str, int]] = set()
        ctx = context
        self._agents = SceneUpdateChannel(topics.TOPIC_AGENTS, context=ctx)
        self._paths = SceneUpdateChannel(topics.TOPIC_PATHS, context=ctx)
        self._plans = SceneUpdateChannel(topics.TOPIC_PLANS, context=ctx)
        self._assignments = SceneUpdateChannel(topics.TOPIC_ASSIGNMENTS, context=ctx)
        self._frontiers = SceneUpdateChannel(topics.TOPIC_FRONTIERS, context=ctx)
        self._routes = SceneUpdateChannel(topics.TOPIC_ROUTES, context=ctx)
        self._run = foxglove.Channel(topics.TOPIC_RUN, schema=_RUN_SCHEMA, context=ctx)
        self._presence = foxglove.Channel(
            topics.TOPIC_PRESENCE, schema=_PRESENCE_SCHEMA, context=ctx
        )

    # -- input ----------------------------------------------------------------------------

    def take(self, key: str, payload: bytes, t_ns: int) -> None:
        """Derive what one raw message shows; a bad one is counted, never raised."""
        if self._draws_nothing(key):
            return
        try:
            message: Message = codec.decode(payload)
            self._take(key, message, t_ns)
        except (ProtocolError, GridMapError) as exc:
            kind = type(exc).__name__
            if not self.rejected[kind]:
                log.warning("recording: a message on %s was not understood: %s", key, exc)
            self.rejected[kind] += 1

    def presence(self, event: str, key: str, t_ns: int) -> None:
        """Log a liveliness join ('alive') or drop ('gone')."""
        self._presence.log({"event": event, "key": key}, log_time=t_ns)

    def flush(self, t_ns: int) -> None:
        """Publish every layer whose grid changed since it was last published."""
        for layer, dirty in self._dirty.items():
            if dirty:
                self._publish_grid(layer, t_ns)

    def cells(self, layer: Layer = "floor") -> npt.NDArray[np.int8] | None:
        """The merged grid of ``layer`` so far (None before its first delta)."""
        replica = self.maps.get(layer)
        return None if replica is None else replica.cells

    # -- per message ----------------------------------------------------------------------

    def _draws_nothing(self, key: str) -> bool:
        """Whether the message on ``key`` cannot change a derived channel, unread.

        A vehicle's status only places its marker until a pose or report has (about half
        of an exploration's messages are statuses), so a located vehicle's statuses are not
        decoded: they are in the file as raw messages, but not checked by the view.
        """
        if not key.endswith("/status"):
            return False
        parts = key.split("/")
        return len(parts) == 5 and parts[2] == "agent" and parts[3] in self._where

    def _take(self, key: str, message: Message, t_ns: int) -> None:
        if isinstance(message, MapDelta):
            self._take_delta(key, message, t_ns)
        elif isinstance(message, Pose):
            where = _Where(message.x_m, message.y_m, message.z_m, message.yaw_rad, message.frame)
            self._move(message.agent_id, where, t_ns)
        elif isinstance(message, AgentStatus):
            if message.agent_id not in self._where:
                self._move(
                    message.agent_id,
                    _Where(message.x_m, message.y_m, message.z_m, 0.0, "map"),
                    t_ns,
                )
        elif isinstance(message, Report | InspectionReport):
            self._take_report(message, t_ns)
        elif isinstance(message, Assignment):
            self._take_assignment(message, t_ns)
        elif isinstance(message, Route):
            self._take_route(message, t_ns)
        elif isinstance(message, CoordStatus):
            self._run.log(
                {
                    "iteration": message.iteration,
                    "state": message.state,
                    "agents": list(message.agents),
                    "epoch": message.epoch,
                },
                log_time=t_ns,
            )

    def _take_delta(self, key: str, delta: MapDelta, t_ns: int) -> None:
        replica = self.maps.get(delta.layer)
        if replica is None:
            replica = MapReplica(delta.geometry, layer=delta.layer)
            self.maps[delta.layer] = replica
            self._grid_channels[delta.layer] = GridChannel(
                f"{topics.TOPIC_MAP}/{delta.layer}", context=self.context
            )
            self._grid_ns[delta.layer] = t_ns - self.grid_period_ns
        offer = replica.offer(delta)
        if offer in ("held", "overflow") and delta.agent_id != COORD_ID:
            self._gap(key, delta)
        if offer == "applied":
            self._dirty[delta.layer] = True
        from_coordinator = delta.agent_id == COORD_ID
        if self._dirty.get(delta.layer) and (
            from_coordinator or t_ns - self._grid_ns[delta.layer] >= self.grid_period_ns
        ):
            self._publish_grid(delta.layer, t_ns, frontiers=from_coordinator)

    def _gap(self, key: str, delta: MapDelta) -> None:
        if (delta.agent_id, delta.epoch) in self._gaps:
            return
        self._gaps.add((delta.agent_id, delta.epoch))
        log.info(
            "recording: %s's map deltas before seq %d were not seen; asking for its snapshot",
            delta.agent_id,
            delta.seq,
        )
        if self.on_gap is not None:
            self.on_gap(key.split("/")[1], delta.agent_id)

    def _publish_grid(self, layer: Layer, t_ns: int, *, frontiers: bool = True) -> None:
        replica = self.maps[layer]
        geometry = replica.geometry
        self._grid_channels[layer].log(
            scene.grid_message(replica.cells, geometry, t_ns), log_time=t_ns
        )
        self._dirty[layer] = False
        self._grid_ns[layer] = t_ns
        if layer == "floor" and frontiers:
            self._publish_frontiers(replica.cells, geometry, t_ns)

    def _publish_frontiers(
        self, cells: npt.NDArray[np.int8], geometry: GridGeometry, t_ns: int
    ) -> None:
        entity = scene.frontier_entity(scene.frontier_cells(cells), geometry, t_ns)
        self._frontiers.log(SceneUpdate(entities=[entity]), log_time=t_ns)

    def _move(self, agent_id: str, where: _Where, t_ns: int) -> None:
        self._where[agent_id] = where
        w = where
        entity = scene.agent_entity(
            agent_id, x_m=w.x_m, y_m=w.y_m, z_m=w.z_m, yaw_rad=w.yaw_rad, frame=w.frame, t_ns=t_ns
        )
        self._agents.log(SceneUpdate(entities=[entity]), log_time=t_ns)
        channel = self._pose_channels.get(agent_id)
        if channel is None:
            channel = PoseInFrameChannel(topics.pose_topic(agent_id), context=self.context)
            self._pose_channels[agent_id] = channel
        pose = scene.pose_in_frame(
            x_m=w.x_m, y_m=w.y_m, z_m=w.z_m, yaw_rad=w.yaw_rad, frame=w.frame, t_ns=t_ns
        )
        channel.log(pose, log_time=t_ns)

    def _frame(self, agent_id: str) -> str:
        where = self._where.get(agent_id)
        return "map" if where is None else where.frame

    def _take_report(self, report: Report | InspectionReport, t_ns: int) -> None:
        """A driven path (one entity per iteration, one per inspection) and where it ended."""
        agent = report.agent_id
        frame = self._frame(agent)
        if report.path_xy.shape[0] >= 2:
            part = report.iteration if isinstance(report, Report) else "inspection"
            entity = scene.path_entity(f"path/{agent}/{part}", agent, report.path_xy, frame, t_ns)
            self._paths.log(SceneUpdate(entities=[entity]), log_time=t_ns)
        z = self._where[agent].z_m if agent in self._where else 0.0
        self._move(agent, _Where(report.x_m, report.y_m, z, report.yaw_rad, frame), t_ns)

    def _take_assignment(self, assignment: Assignment, t_ns: int) -> None:
        agent = assignment.agent_id
        ids = [f"assign/{agent}", f"plan/{agent}"]
        if not assignment.has_goal:
            self._assignments.log(scene.delete_entities(ids[:1], t_ns), log_time=t_ns)
            self._plans.log(scene.delete_entities(ids[1:], t_ns), log_time=t_ns)
            return
        where = self._where.get(agent)
        goal = (assignment.goal_x_m, assignment.goal_y_m)
        start = goal if where is None else (where.x_m, where.y_m)
        frame = self._frame(agent)
        entity = scene.assignment_entity(agent, start, goal, frame, t_ns)
        self._assignments.log(SceneUpdate(entities=[entity]), log_time=t_ns)
        # Planned paths travel with assignments once the coordinator sends them (path_xy).
        planned: Any = getattr(assignment, "path_xy", None)
        if planned is not None and np.asarray(planned).shape[0] >= 2:
            plan = scene.path_entity(
                ids[1], agent, np.asarray(planned), frame, t_ns, thickness_m=0.03, alpha=0.5
            )
            self._plans.log(SceneUpdate(entities=[plan]), log_time=t_ns)

    def _take_route(self, route: Route, t_ns: int) -> None:
        stops = [(float(route.path_xy[i, 0]), float(route.path_xy[i, 1])) for i in route.stops]
        entity = scene.route_entity(
            route.agent_id, route.path_xy, stops, self._frame(route.agent_id), t_ns
        )
        self._routes.log(SceneUpdate(entities=[entity]), log_time=t_ns)
