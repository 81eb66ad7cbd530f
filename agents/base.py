"""What every vehicle agent shares: its config, its owner loop, status and the handshake.

An agent is one vehicle, one owner loop, one bus session. It publishes its status every
``status_period_s`` for as long as it runs: "ready" whenever it has no work pending, so a
coordinator that dropped it (a hung process past its lease, a partition) or a restarted
coordinator sees it ready again and plans for it (a put made before the coordinator's
subscriber is known is dropped, so once is never enough). The status carries the join
handshake: the world fingerprint, the session id, the last iteration executed and the
last map delta published. A coordinator that refuses the process (another world, the id
taken by another live process) says so on its status stream, in order with its run state,
and the agent leaves with :class:`~agents.errors.AgentRefusedError`.

The agent watches the coordinator's liveliness token: when it goes, the agent logs it
once, holds position (drops the order it had not started), keeps its map and state and
goes on announcing "ready"; if no coordinator is back within ``coordinator_timeout_s`` it
leaves with :class:`~agents.errors.CoordinatorLostError`. Control messages can be lost in
a partition, so when a coordinator (re)appears, and every ``idle_query_s`` while idle, the
agent reads the run state by a query on the coordinator's status key: a "done" it missed
ends the agent as the broadcast would have. The "done" says how the run ended (completed,
stopped, failed, and why): the agent logs it and keeps it in its stats.

Until a coordinator gives it work (and again whenever one appears or goes) the status also
carries the odometry and the path driven from the start pose (:mod:`agents.driven_path`),
so a coordinator restarted mid-run draws and counts the driving done before it.

It serves until the run is done (or it is stopped), and says "done" itself on the way out.
What the work is (exploration assignments, inspection routes) is the subclass's business:
it wires its own streams in :meth:`VehicleAgent._wire` and does slow work in
:meth:`VehicleAgent._tick`, never in a handler.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from agents.authority import PlanningAuthority
from agents.backend import VehicleBackend
from agents.driven_path import DrivenPath
from agents.errors import AgentConfigError, AgentRefusedError, CoordinatorLostError
from agents.stand_in import StandInHost
from gridmap.errors import GridMapError
from protocol import codec, keys
from protocol.config import load_config
from protocol.errors import ProtocolError, UnknownMessageError
from protocol.loop import Clock, OwnerLoop
from protocol.messages import (
    AGENT_KINDS,
    AgentKind,
    AgentState,
    AgentStatus,
    CoordStatus,
    Message,
    Refusal,
    RunOutcome,
    is_world_id,
)
from protocol.port import BusPort

log = logging.getLogger(__name__)

#: How long one turn of the agent's loop waits for a message.
TURN_S = 0.02


@dataclass(frozen=True, slots=True, kw_only=True)
class AgentConfig:
    """Parameters of one agent; ``kind`` says what vehicle it is (data, not a class)."""

    agent_id: str
    kind: AgentKind = "ugv"
    fleet: str = "default"
    horizon_m: float = 5.0
    sense_step_m: float = 0.5
    status_period_s: float = 0.2
    map_wait_s: float = 2.0
    query_timeout_s: float = 2.0
    epoch: int = 0
    #: Fingerprint of the world map this agent runs on ('' = not checked); see
    #: :func:`gridmap.fingerprint.map_fingerprint`.
    world_id: str = ""
    #: How long a lost coordinator is waited for (holding position) before the agent leaves.
    coordinator_timeout_s: float = 60.0
    #: While idle this long, the agent re-reads the coordinator's run state by a query.
    idle_query_s: float = 2.0

    def __post_init__(self) -> None:
        keys.check_chunk(self.agent_id, "agent_id")
        keys.check_chunk(self.fleet, "fleet")
        if self.kind not in AGENT_KINDS:
            raise AgentConfigError(f"kind must be one of {AGENT_KINDS}, got {self.kind!r}")
        if not is_world_id(self.world_id):
            raise AgentConfigError(
                f"world_id must be a lowercase hex fingerprint of at most 64 digits ('' = not "
                f"checked), got {self.world_id!r}"
            )
        for name in (
            "horizon_m",
            "sense_step_m",
            "status_period_s",
            "map_wait_s",
            "query_timeout_s",
            "coordinator_timeout_s",
            "idle_query_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise AgentConfigError(f"{name} must be > 0, got {value}")
        if self.epoch < 0:
            raise AgentConfigError(f"epoch must be >= 0, got {self.epoch}")

    @classmethod
    def from_file(cls, path: str | Path) -> AgentConfig:
        """Load from a TOML file of field names (missing keys keep their defaults)."""
        return load_config(cls, path)


@dataclass(slots=True)
class AgentStats:
    """What an agent counted during a run."""

    iterations: int = 0
    distance_m: float = 0.0
    deltas_sent: int = 0
    rejected: Counter[str] = field(default_factory=Counter)
    #: The team the coordinator's last membership put this agent in (-1: none).
    team: int = -1
    #: How the coordinator said the run ended ('' if it did not say, or the agent stopped
    #: first), and why (its "done" status, :class:`~protocol.messages.CoordStatus`).
    run_outcome: RunOutcome = ""
    run_reason: str = ""
    #: The last iteration the coordinator's "done" counted (-1: none came).
    run_iterations: int = -1


class VehicleAgent:
    """The shared half of a vehicle agent: owner loop, status, ready/done handshake."""

    def __init__(
        self,
        bus: BusPort,
        config: AgentConfig,
        *,
        vehicle: VehicleBackend,
        clock: Clock = time.monotonic,
    ) -> None:
        self.bus = bus
        self.config = config
        self.vehicle = vehicle
        self.loop = OwnerLoop(
            bus, name=config.agent_id, rejects=(ProtocolError, GridMapError), clock=clock
        )
        self.stats = AgentStats(rejected=self.loop.rejected)
        #: The planner this agent takes orders from, and its team (:mod:`agents.authority`).
        self.authority = PlanningAuthority(config.agent_id)
        #: Set once work arrived.
        self.engaged = False
        self.done = False
        #: The coordinator's refusal of this process, once it came.
        self.refusal: Refusal | None = None
        self._k_status = keys.agent_key(config.fleet, config.agent_id, "status")
        self._k_coord_status = keys.coord_key(config.fleet, "status")
        #: When the coordinator's token went (None: present, or never seen).
        self._coord_lost_at: float | None = None
        self._coord_seen = False
        self._query_due = False
        self._last_work_at = 0.0
        self._last_query_at = -math.inf
        #: The start pose and the path driven from it (set when the run starts).
        self.driven: DrivenPath | None = None
        #: Whether statuses carry the driven path: until a coordinator gives work, again
        #: whenever one appears or goes (a restarted coordinator starts its record from it).
        self._path_due = True

    def key(self, stream: keys.Stream) -> str:
        """The key of one of this agent's own streams."""
        return keys.agent_key(self.config.fleet, self.config.agent_id, stream)

    def run(
        self, stop: threading.Event | None = None, *, host: StandInHost | None = None
    ) -> AgentStats:
        """Serve until the coordinator says the run is done (or ``stop`` is set).

        With ``host``, this UGV hosts its team's coordinator while the centre is out of
        reach and it is elected (:mod:`agents.stand_in`); the stand-in ends with the run.

        Raises:
            AgentRefusedError: the coordinator refused this process; the message says why.
            CoordinatorLostError: the coordinator went and did not come back in time.
        """
        fleet = self.config.fleet
        self._wire()
        self.loop.subscribe(self._k_coord_status, self._take_coord_status)
        self.loop.subscribe(keys.coord_key(fleet, keys.TEAMS_TOPIC), self._take_membership)
        self.loop.watch(
            keys.alive_pattern(fleet, "coordinator"),
            on_join=self._coordinator_joined,
            on_drop=self._coordinator_left,
        )
        self.bus.publisher(self._k_status, "control")
        if host is not None:
            host.watch(self.loop, self.bus)
        # Last, so that whoever sees this agent appear can already reach all it listens on.
        self.bus.declare_token(keys.alive_key(fleet, "agent", self.config.agent_id, self.bus.zid))
        try:
            return self._serve(stop, host)
        finally:
            if host is not None:
                host.close(run_over=self.done)

    def _serve(self, stop: threading.Event | None, host: StandInHost | None) -> AgentStats:
        start = self.vehicle.pose()
        self.driven = DrivenPath((start.x_m, start.y_m))
        self._start()
        self._last_work_at = self.loop.clock()
        last_status = -math.inf
        while not self.done and not (stop is not None and stop.is_set()):
            now = self.loop.clock()
            if now - last_status >= self.config.status_period_s:
                self.publish_status("moving" if self._busy() else "ready")
                last_status = now
            self.loop.step(TURN_S)
            self._watch_coordinator()
            if host is not None and not self.done:
                host.tick(
                    centre_present=self.loop.presence.alive(keys.COORD_ID),
                    centre_seen=self._coord_seen,
                )
            if not self.done:
                self._tick()
        if self.refusal is not None:
            raise AgentRefusedError(
                f"{self.config.agent_id}: the coordinator refused this agent: {self.refusal.detail}"
            )
        self.publish_status("done")
        return self.stats

    def _take_coord_status(self, key: str, payload: bytes) -> None:
        # One stream for the run state and refusals: Zenoh keeps one key's samples in order,
        # not samples of two keys, so a refusal is never overtaken by the "done" after it.
        message: Message = codec.decode(payload)
        if isinstance(message, Refusal):
            self._take_refusal(message)
        elif not isinstance(message, CoordStatus):
            raise UnknownMessageError(f"a {type(message).__name__} on {key}")
        elif message.state == "done":
            if not self.done and self.refusal is None:
                self._note_end(message)
            self.done = True

    def _note_end(self, status: CoordStatus) -> None:
        """Log how the coordinator said the run ended, and keep it in the stats."""
        self.stats.run_outcome, self.stats.run_reason = status.outcome, status.reason
        self.stats.run_iterations = status.iteration
        outcome = status.outcome or "ended"
        why = f": {status.reason}" if status.reason else ""
        level = logging.ERROR if status.outcome == "failed" else logging.INFO
        log.log(
            level,
            "%s: the coordinator says the run %s after %d iterations%s",
            self.config.agent_id,
            outcome,
            status.iteration,
            why,
        )

    def _take_membership(self, key: str, payload: bytes) -> None:
        self.authority.take_membership_payload(key, payload)
        self.stats.team = self.authority.team_id

    def _take_refusal(self, refusal: Refusal) -> None:
        if refusal.agent_id != self.config.agent_id:
            return  # another agent's
        if refusal.epoch != self.config.epoch or refusal.zid not in ("", self.bus.zid):
            return  # another process with this id was refused, not this one
        log.error("%s: refused by the coordinator: %s", self.config.agent_id, refusal.detail)
        self.refusal = refusal
        self.done = True

    # -- the coordinator's presence -------------------------------------------------------

    def _coordinator_joined(self, ident: str) -> None:
        if self._coord_lost_at is not None:
            log.warning(
                "%s: a coordinator is back after %.1f s; re-reading the run state",
                self.config.agent_id,
                self.loop.clock() - self._coord_lost_at,
            )
        self._coord_lost_at = None
        self._coord_seen = True
        self._query_due = True
        self._path_due = True

    def _coordinator_left(self, ident: str) -> None:
        if self.loop.presence.anyone():
            # A stand-in handed back to the centre (or the centre went, its stand-in is
            # here): only the orders of the one that went are void.
            log.info("%s: coordinator %s went; another is here", self.config.agent_id, ident)
            self._hold(ident)
            return
        self._coord_lost_at = self.loop.clock()
        log.warning(
            "%s: lost the coordinator; holding position with map and state kept, waiting up "
            "to %.0f s for it to come back",
            self.config.agent_id,
            self.config.coordinator_timeout_s,
        )
        self._path_due = True
        self._hold()

    def _watch_coordinator(self) -> None:
        """Leave after the coordinator's deadline; re-read its state when due."""
        now = self.loop.clock()
        lost_at = self._coord_lost_at
        if lost_at is not None and now - lost_at > self.config.coordinator_timeout_s:
            raise CoordinatorLostError(
                f"{self.config.agent_id}: no coordinator for "
                f"{self.config.coordinator_timeout_s:.0f} s (coordinator_timeout_s): leaving"
            )
        if not self.loop.presence.anyone():
            return  # nobody to ask: asked when a coordinator (re)appears
        idle = not self._busy() and now - self._last_work_at >= self.config.idle_query_s
        if self._query_due or (idle and now - self._last_query_at >= self.config.idle_query_s):
            self._query_due = False
            self._last_query_at = now
            # Without blocking: the coordinator may be querying this agent at the same time.
            self.loop.ask(
                self._k_coord_status,
                self._take_coord_status,
                timeout_s=self.config.query_timeout_s,
            )

    def worked(self) -> None:
        """Note that work arrived (a subclass calls it): the agent is not idle."""
        self.engaged = True
        self._last_work_at = self.loop.clock()
        self._path_due = False  # the coordinator giving work has this agent's record

    def drove(self, path_xy: npt.NDArray[np.float32]) -> None:
        """Note an (n, 2) polyline the vehicle drove (a subclass calls it after a drive)."""
        if self.driven is not None:
            self.driven.extend(path_xy)

    def publish_status(self, state: AgentState) -> None:
        """Publish this agent's status at its current pose."""
        pose = self.vehicle.pose()
        status = AgentStatus(
            agent_id=self.config.agent_id,
            kind=self.config.kind,
            state=state,
            epoch=self.config.epoch,
            stamp_s=pose.t_s,
            x_m=pose.x_m,
            y_m=pose.y_m,
            last_map_seq=self._last_map_seq(),
            last_iteration=self._last_iteration(),
            world_id=self.config.world_id,
            zid=self.bus.zid,
            planner_epoch=self.authority.epoch,
            planner_issuer=self.authority.issuer,
            team=self.authority.team_id,
            distance_m=self.stats.distance_m,
            path_xy=self._status_path(),
        )
        self.bus.put(self._k_status, codec.encode(status), "control")

    def _status_path(self) -> npt.NDArray[np.float32]:
        if self.driven is None or not self._path_due:
            return np.zeros((0, 2), dtype=np.float32)
        return self.driven.array()

    # -- what a kind of agent adds --------------------------------------------------------

    def _wire(self) -> None:
        """Subscribe to this agent's own streams and declare its publishers."""

    def _start(self) -> None:
        """Work before the loop starts (e.g. a first observation)."""

    def _tick(self) -> None:
        """Work after each turn of the loop (e.g. executing a pending order)."""

    def _last_map_seq(self) -> int:
        """Seq of the last map delta this agent published (-1: it publishes none)."""
        return -1

    def _last_iteration(self) -> int:
        """The last iteration this agent executed (-1: none, or it has no iterations)."""
        return -1

    def _busy(self) -> bool:
        """Whether work is pending (the status then says "moving", not "ready")."""
        return False

    def _hold(self, issuer: str | None = None) -> None:
        """The coordinator is gone (``issuer``: only that one): drop work not yet started
        (of ``issuer``), keep map and state."""
