"""The inspection agent: follows a whole route and triggers its camera at the stops.

Thesis ch. 2 (watchman routes): the coordinator plans every robot's tour and publishes it
as one :class:`~protocol.messages.Route` on the robot's ``route`` stream; the agent drives
(or flies) it, captures at each viewpoint facing the viewpoint's heading, and answers with
an :class:`~protocol.messages.InspectionReport` (the path it actually travelled and the
targets its camera saw) on its ``inspection-report`` stream, so the plan can be checked
against what happened.
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np

from agents.backend import TargetCamera, VehicleBackend, VehiclePose
from agents.base import AgentConfig, VehicleAgent
from protocol import codec
from protocol.errors import ProtocolError
from protocol.loop import Clock
from protocol.messages import InspectionReport, Route
from protocol.port import BusPort


class InspectionAgent(VehicleAgent):
    """Drives routes it is given and reports what its camera saw."""

    def __init__(
        self,
        bus: BusPort,
        config: AgentConfig,
        *,
        vehicle: VehicleBackend,
        camera: TargetCamera,
        clock: Clock = time.monotonic,
    ) -> None:
        super().__init__(bus, config, vehicle=vehicle, clock=clock)
        self.camera = camera
        self._routes: list[Route] = []
        self._k_report = self.key("inspection-report")

    def _wire(self) -> None:
        self.loop.subscribe(self.key("route"), self._take_route)
        self.bus.publisher(self._k_report, "control")

    def _take_route(self, key: str, payload: bytes) -> None:
        route = codec.decode(payload, Route)
        if route.agent_id != self.config.agent_id:
            raise ProtocolError(f"route for {route.agent_id} on my key")
        self.worked()
        self._routes.append(route)

    def _busy(self) -> bool:
        return bool(self._routes)

    def _tick(self) -> None:
        while self._routes:
            self._drive(self._routes.pop(0))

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
        self.stats.distance_m += offset
        self.stats.iterations += 1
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
