"""The inspection coordinator: hands each robot its watchman route and collects reports.

The routes come from the watchman planner (:mod:`coordinator.watchman`); this service only
moves them over the bus. It waits for the fleet, publishes one
:class:`~protocol.messages.Route` per robot, waits for every live robot's report (robots
that vanish are dropped by liveliness) and returns what each robot travelled and saw.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from coordinator.errors import CoordinatorError
from protocol import codec, keys
from protocol.bus import Bus, Envelope, Inbox
from protocol.errors import ProtocolError
from protocol.messages import AgentStatus, CoordStatus, InspectionReport, Route

log = logging.getLogger(__name__)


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
        self, bus: Bus, config: InspectionServiceConfig, routes: Mapping[str, Route]
    ) -> None:
        self.bus = bus
        self.config = config
        self.routes = dict(routes)
        self.rejected: Counter[str] = Counter()
        self._inbox = Inbox()
        self._alive: dict[str, set[str]] = {a: set() for a in routes}
        self._ready: set[str] = set()
        self._epoch: dict[str, int] = {}
        self._outcomes = {
            a: RobotOutcome(agent_id=a, planned_m=r.length_m) for a, r in routes.items()
        }

    def _handle(self, envelope: Envelope) -> None:
        try:
            if envelope.tag == "alive":
                alive = keys.parse_alive_key(envelope.key)
                zids = self._alive.setdefault(alive.ident, set())
                if envelope.kind == "alive":
                    zids.add(alive.zid)
                else:
                    zids.discard(alive.zid)
            elif envelope.tag == "status":
                status = codec.decode(envelope.payload, AgentStatus)
                if keys.parse_agent_key(envelope.key).agent_id != status.agent_id:
                    raise ProtocolError(f"status of {status.agent_id} on {envelope.key}")
                if status.state == "ready" and status.agent_id in self.routes:
                    self._ready.add(status.agent_id)
                    self._epoch[status.agent_id] = status.epoch
            elif envelope.tag == "report":
                self._take_report(envelope)
        except ProtocolError as exc:
            kind = type(exc).__name__
            if self.rejected[kind] == 0:
                log.warning("rejected a message on %s: %s", envelope.key, exc)
            self.rejected[kind] += 1

    def _take_report(self, envelope: Envelope) -> None:
        report = codec.decode(envelope.payload, InspectionReport)
        if keys.parse_agent_key(envelope.key).agent_id != report.agent_id:
            raise ProtocolError(f"report of {report.agent_id} on {envelope.key}")
        outcome = self._outcomes.get(report.agent_id)
        if outcome is None or outcome.reported:
            return
        outcome.travelled_m = report.distance_m
        outcome.seen = frozenset(int(t) for t in report.seen_ids)
        outcome.path_xy = report.path_xy.copy()
        outcome.reported = True

    def _pump(self, done: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not done():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            envelope = self._inbox.get(min(left, 0.05))
            if envelope is not None:
                self._handle(envelope)
        return True

    def _live(self, agent: str) -> bool:
        return bool(self._alive.get(agent))

    def run(self, stop: threading.Event | None = None) -> InspectionRun:
        """Send every route, wait for the reports, say done (``stop`` ends the waits)."""
        started = time.monotonic()
        fleet = self.config.fleet
        self.bus.subscribe(keys.all_agents_key(fleet, "status"), self._inbox, "status")
        self.bus.subscribe(keys.all_agents_key(fleet, "inspection-report"), self._inbox, "report")
        self.bus.watch_liveliness(keys.alive_pattern(fleet, "agent"), self._inbox, "alive")
        self.bus.declare_token(keys.alive_key(fleet, "coordinator", keys.COORD_ID, self.bus.zid))
        k_status = keys.coord_key(fleet, "status")
        self.bus.publisher(k_status, "control")
        wanted = set(self.routes)
        stopped = stop.is_set if stop is not None else (lambda: False)
        if not self._pump(
            lambda: stopped() or wanted <= {a for a in self._ready if self._live(a)},
            self.config.join_timeout_s,
        ):
            missing = sorted(wanted - self._ready)
            raise CoordinatorError(f"agents {missing} did not join within the join timeout")
        if stopped():
            return InspectionRun(
                robots=dict(sorted(self._outcomes.items())),
                rejected=self.rejected,
                wall_time_s=time.monotonic() - started,
            )
        for agent, route in sorted(self.routes.items()):
            self.bus.put(keys.agent_key(fleet, agent, "route"), codec.encode(route), "control")
        self._pump(
            lambda: all(o.reported or not self._live(a) for a, o in self._outcomes.items()),
            self.config.report_timeout_s,
        )
        status = CoordStatus(iteration=0, state="done", agents=tuple(sorted(self.routes)))
        deadline = time.monotonic() + 2.0
        while any(self._live(a) for a in self.routes) and time.monotonic() < deadline:
            self.bus.put(k_status, codec.encode(status), "control")
            self._pump(lambda: not any(self._live(a) for a in self.routes), 0.2)
        return InspectionRun(
            robots=dict(sorted(self._outcomes.items())),
            rejected=self.rejected,
            wall_time_s=time.monotonic() - started,
        )
