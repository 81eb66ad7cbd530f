"""The inspection agent: follows a whole route and triggers its camera at the stops.

Thesis ch. 2 (watchman routes): the coordinator plans every robot's tour and publishes it
as one :class:`~protocol.messages.Route`; the agent drives (or flies) it, captures at each
viewpoint facing the viewpoint's heading, and reports the path it actually travelled and
the targets its camera saw, so the plan can be checked against what happened.
"""

from __future__ import annotations

import itertools
import logging
import math
import threading
import time
from collections import Counter

import numpy as np

from agents.backend import TargetCamera, VehicleBackend, VehiclePose
from agents.ugv import AgentConfig, status_message
from protocol import codec, keys
from protocol.bus import Bus, Envelope, Inbox
from protocol.errors import ProtocolError
from protocol.messages import CoordStatus, InspectionReport, Route

log = logging.getLogger(__name__)


class InspectionAgent:
    """Drives routes it is given and reports what its camera saw."""

    def __init__(
        self, bus: Bus, config: AgentConfig, *, vehicle: VehicleBackend, camera: TargetCamera
    ) -> None:
        self.bus = bus
        self.config = config
        self.vehicle = vehicle
        self.camera = camera
        self.rejected: Counter[str] = Counter()
        self.distance_m = 0.0
        self._inbox = Inbox()
        self._routed = False
        self._done = False
        fleet, me = config.fleet, config.agent_id
        self._k_status = keys.agent_key(fleet, me, "status")
        self._k_report = keys.agent_key(fleet, me, "inspection-report")

    def run(self, stop: threading.Event | None = None) -> float:
        """Serve until the coordinator says done; return the distance travelled."""
        fleet, me = self.config.fleet, self.config.agent_id
        self.bus.subscribe(keys.agent_key(fleet, me, "route"), self._inbox, "route")
        self.bus.subscribe(keys.coord_key(fleet, "status"), self._inbox, "coord-status")
        self.bus.publisher(self._k_status, "control")
        self.bus.publisher(self._k_report, "control")
        self.bus.declare_token(keys.alive_key(fleet, "agent", me, self.bus.zid))
        last_status = -math.inf
        while not self._done and not (stop is not None and stop.is_set()):
            now = time.monotonic()
            if not self._routed and now - last_status >= self.config.status_period_s:
                self._status("ready")
                last_status = now
            envelope = self._inbox.get(0.02)
            if envelope is not None:
                self._handle(envelope)
        self._status("done")
        return self.distance_m

    def _handle(self, envelope: Envelope) -> None:
        try:
            if envelope.tag == "route":
                route = codec.decode(envelope.payload, Route)
                if route.agent_id != self.config.agent_id:
                    raise ProtocolError(f"route for {route.agent_id} on my key")
                self._routed = True
                self._drive(route)
            elif envelope.tag == "coord-status":
                self._done = codec.decode(envelope.payload, CoordStatus).state == "done"
        except ProtocolError as exc:
            kind = type(exc).__name__
            if self.rejected[kind] == 0:
                log.warning("%s: rejected a message: %s", self.config.agent_id, exc)
            self.rejected[kind] += 1

    def _drive(self, route: Route) -> None:
        start = self.vehicle.pose()
        points = [(float(x), float(y)) for x, y in route.path_xy]
        seen: set[int] = set()
        travelled: list[VehiclePose] = [start]
        # Drive stop to stop so the camera fires where the vehicle really is at each stop.
        legs = [0, *(int(s) for s in route.stops), len(points) - 1]
        stop_at = dict(zip((int(s) for s in route.stops), route.stop_yaw_rad, strict=True))
        offset = 0.0
        for a, b in itertools.pairwise(legs):
            here = self.vehicle.pose()
            leg = [(here.x_m, here.y_m), *points[a + 1 : b + 1]] if b > a else []
            poses = self.vehicle.move_along(leg, max_distance_m=math.inf) if len(leg) > 1 else []
            travelled.extend(
                VehiclePose(
                    x_m=p.x_m,
                    y_m=p.y_m,
                    yaw_rad=p.yaw_rad,
                    t_s=p.t_s,
                    travelled_m=offset + p.travelled_m,
                )
                for p in poses
            )
            if poses:
                offset += poses[-1].travelled_m
            if b in stop_at:
                at = self.vehicle.pose()
                seen.update(int(t) for t in self.camera.capture(at.x_m, at.y_m, float(stop_at[b])))
        self.distance_m += offset
        end = self.vehicle.pose()
        report = InspectionReport(
            plan_id=route.plan_id,
            agent_id=self.config.agent_id,
            epoch=self.config.epoch,
            distance_m=offset,
            x_m=end.x_m,
            y_m=end.y_m,
            yaw_rad=end.yaw_rad,
            stamp_s=end.t_s,
            path_xy=np.array([(p.x_m, p.y_m) for p in travelled], dtype=np.float32),
            seen_ids=np.array(sorted(seen), dtype=np.uint32),
        )
        self.bus.put(self._k_report, codec.encode(report), "control")

    def _status(self, state: str) -> None:
        status = status_message(self.config, self.vehicle.pose(), state)
        self.bus.put(self._k_status, codec.encode(status), "control")
