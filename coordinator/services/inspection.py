"""The inspection coordinator: hands each robot its watchman route and collects reports.

The routes come from the watchman planner (:mod:`coordinator.watchman`); this service only
moves them over the bus. It waits for the fleet, publishes one
:class:`~protocol.messages.Route` per robot, waits for every live robot's report (robots
that vanish are dropped by liveliness) and returns what each robot travelled and saw.
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from coordinator.errors import CoordinatorError
from protocol import codec, keys
from protocol.errors import ProtocolError
from protocol.loop import Clock, OwnerLoop
from protocol.messages import AgentStatus, CoordStatus, InspectionReport, Route
from protocol.port import BusPort


@dataclass(frozen=True, slots=True, kw_only=True)
class InspectionServiceConfig:
    """Parameters of the inspection coordinator."""

    fleet: str = "default"
    join_timeout_s: float = 60.0
    report_timeout_s: float = 120.0

    def __post_init__(self) -> None:
        keys.check_chunk(self.fleet, "fleet")
        if not (self.join_timeout_s > 0 and self.report_timeout_s > 0):
            raise CoordinatorError("join_timeout_s and report_timeout_s must be > 0")


@dataclass(slots=True, kw_only=True)
class RobotOutcome:
    """What one robot was asked to do and what it did."""

    agent_id: str
    planned_m: float
    travelled_m: float = 0.0
    seen: frozenset[int] = frozenset()
    path_xy: npt.NDArray[np.float32] = field(
        default_factory=lambda: np.zeros((0, 2), dtype=np.float32)
    )
    reported: bool = False


@dataclass(slots=True, kw_only=True)
class InspectionRun:
    """The result of executing a plan."""

    robots: dict[str, RobotOutcome]
    rejected: Counter[str]
    wall_time_s: float

    @property
    def seen(self) -> frozenset[int]:
        """Targets seen by any robot."""
        return frozenset().union(*(r.seen for r in self.robots.values()))


class InspectionCoordinator:
    """Executes a set of routes (one per agent id) over the bus."""

    def __init__(
        self,
        bus: BusPort,
        config: InspectionServiceConfig,
        routes: Mapping[str, Route],
        *,
        clock: Clock = time.monotonic,
    ) -> None:
        self.bus = bus
        self.config = config
        self.routes = dict(routes)
        self.loop = OwnerLoop(bus, name="inspection", clock=clock)
        self.rejected = self.loop.rejected
        self._ready: set[str] = set()
        self._outcomes = {
            a: RobotOutcome(agent_id=a, planned_m=r.length_m) for a, r in routes.items()
        }

    def _take_status(self, key: str, payload: bytes) -> None:
        status = codec.decode(payload, AgentStatus)
        if keys.parse_agent_key(key).agent_id != status.agent_id:
            raise ProtocolError(f"status of {status.agent_id} on {key}")
        if status.state == "ready" and status.agent_id in self.routes:
            self._ready.add(status.agent_id)

    def _take_report(self, key: str, payload: bytes) -> None:
        report = codec.decode(payload, InspectionReport)
        if keys.parse_agent_key(key).agent_id != report.agent_id:
            raise ProtocolError(f"report of {report.agent_id} on {key}")
        outcome = self._outcomes.get(report.agent_id)
        if outcome is None or outcome.reported:
            return
        outcome.travelled_m = report.distance_m
        outcome.seen = frozenset(int(t) for t in report.seen_ids)
        outcome.path_xy = report.path_xy.copy()
        outcome.reported = True

    def _result(self, started: float) -> InspectionRun:
        return InspectionRun(
            robots=dict(sorted(self._outcomes.items())),
            rejected=self.rejected,
            wall_time_s=self.loop.clock() - started,
        )

    def run(self, stop: threading.Event | None = None) -> InspectionRun:
        """Send every route, wait for the reports, say done (``stop`` ends the waits)."""
        started = self.loop.clock()
        fleet = self.config.fleet
        alive = self.loop.presence.alive
        self.loop.subscribe(keys.all_agents_key(fleet, "status"), self._take_status)
        self.loop.subscribe(keys.all_agents_key(fleet, "inspection-report"), self._take_report)
        self.loop.watch(keys.alive_pattern(fleet, "agent"))
        self.bus.declare_token(keys.alive_key(fleet, "coordinator", keys.COORD_ID, self.bus.zid))
        k_status = keys.coord_key(fleet, "status")
        self.bus.publisher(k_status, "control")
        wanted = set(self.routes)
        stopped = stop.is_set if stop is not None else (lambda: False)
        if not self.loop.pump(
            lambda: stopped() or wanted <= {a for a in self._ready if alive(a)},
            self.config.join_timeout_s,
        ):
            missing = sorted(wanted - self._ready)
            raise CoordinatorError(f"agents {missing} did not join within the join timeout")
        if stopped():
            return self._result(started)
        for agent, route in sorted(self.routes.items()):
            self.bus.put(keys.agent_key(fleet, agent, "route"), codec.encode(route), "control")
        self.loop.pump(
            lambda: all(o.reported or not alive(a) for a, o in self._outcomes.items()),
            self.config.report_timeout_s,
        )
        done = codec.encode(CoordStatus(iteration=0, state="done", agents=tuple(sorted(wanted))))
        self.loop.send_off(lambda: self.bus.put(k_status, done, "control"), 2.0)
        return self._result(started)
