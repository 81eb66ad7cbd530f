"""What every vehicle agent shares: its config, its owner loop, status and the handshake.

An agent is one vehicle, one owner loop, one bus session. It announces itself "ready"
(repeatedly: a put made before the coordinator's subscriber is known is dropped) until it
is given work, serves until the coordinator's status says "done" (or it is stopped), and
says "done" itself on the way out. What the work is (exploration assignments, inspection
routes) is the subclass's business: it wires its own streams in :meth:`VehicleAgent._wire`
and does slow work in :meth:`VehicleAgent._tick`, never in a handler.
"""

from __future__ import annotations

import math
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from agents.backend import VehicleBackend
from agents.errors import AgentConfigError
from gridmap.errors import GridMapError
from protocol import codec, keys
from protocol.config import load_config
from protocol.errors import ProtocolError
from protocol.loop import Clock, OwnerLoop
from protocol.messages import AGENT_KINDS, AgentKind, AgentState, AgentStatus, CoordStatus
from protocol.port import BusPort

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

    def __post_init__(self) -> None:
        keys.check_chunk(self.agent_id, "agent_id")
        keys.check_chunk(self.fleet, "fleet")
        if self.kind not in AGENT_KINDS:
            raise AgentConfigError(f"kind must be one of {AGENT_KINDS}, got {self.kind!r}")
        for name in (
            "horizon_m",
            "sense_step_m",
            "status_period_s",
            "map_wait_s",
            "query_timeout_s",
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
        #: Set once work arrived: the agent stops announcing "ready".
        self.engaged = False
        self.done = False
        self._k_status = keys.agent_key(config.fleet, config.agent_id, "status")

    def key(self, stream: keys.Stream) -> str:
        """The key of one of this agent's own streams."""
        return keys.agent_key(self.config.fleet, self.config.agent_id, stream)

    def run(self, stop: threading.Event | None = None) -> AgentStats:
        """Serve until the coordinator says the run is done (or ``stop`` is set)."""
        self._wire()
        self.loop.subscribe(keys.coord_key(self.config.fleet, "status"), self._take_coord_status)
        self.bus.publisher(self._k_status, "control")
        # Last, so that whoever sees this agent appear can already reach all it listens on.
        self.bus.declare_token(
            keys.alive_key(self.config.fleet, "agent", self.config.agent_id, self.bus.zid)
        )
        self._start()
        last_status = -math.inf
        while not self.done and not (stop is not None and stop.is_set()):
            now = self.loop.clock()
            if not self.engaged and now - last_status >= self.config.status_period_s:
                self.publish_status("ready")
                last_status = now
            self.loop.step(TURN_S)
            self._tick()
        self.publish_status("done")
        return self.stats

    def _take_coord_status(self, key: str, payload: bytes) -> None:
        if codec.decode(payload, CoordStatus).state == "done":
            self.done = True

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
        )
        self.bus.put(self._k_status, codec.encode(status), "control")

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
