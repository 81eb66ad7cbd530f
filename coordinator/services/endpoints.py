"""The coordinator's bus endpoints, and how it takes each message from the agents.

It subscribes to the agents' map deltas, statuses and reports, watches their liveliness
tokens, serves the map snapshots and the run state, and declares its publishers and its own
token. Every message must come on its sender's own key (else :class:`ProtocolError`, counted
by the owner loop); what it says goes to the part that keeps it: the join handshake
(:mod:`~coordinator.services.admission`) or the iteration's orders
(:mod:`~coordinator.services.orders`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from coordinator.services.admission import Admission
from coordinator.services.authority import TeamsBroadcast
from coordinator.services.broadcast import MapBroadcast
from coordinator.services.orders import IterationOrders
from protocol import codec, keys
from protocol.errors import ProtocolError
from protocol.loop import OwnerLoop
from protocol.messages import AgentStatus, MapDelta, Report
from protocol.port import BusPort, PendingQuery

__all__ = ["Endpoints"]

log = logging.getLogger(__name__)


class Endpoints:
    """Declares the coordinator's endpoints and takes the agents' messages.

    Args:
        bus: the coordinator's bus.
        loop: its owner loop (handlers run there).
        fleet: the fleet.
        admission: the join handshake and the agents' records.
        orders: this iteration's orders and reports.
        broadcast: the map as broadcast (answers snapshot queries).
        iteration: the iteration running now.
        answer_status: the run state, encoded, for a query on the status key.
        finishing: whether the run is over (agents leaving then is no news).
        teams: the planner epochs and the team membership (told the admitted agents'
            statuses; its publisher is declared with the others).
        ident: the id of the coordinator's liveliness token: the centre's, or the UGV a
            stand-in runs for.
    """

    def __init__(
        self,
        *,
        bus: BusPort,
        loop: OwnerLoop,
        fleet: str,
        admission: Admission,
        orders: IterationOrders,
        broadcast: MapBroadcast,
        iteration: Callable[[], int],
        answer_status: Callable[[PendingQuery], bytes | None],
        finishing: Callable[[], bool],
        teams: TeamsBroadcast | None = None,
        ident: str = keys.COORD_ID,
        settings: bytes | None = None,
    ) -> None:
        self.bus = bus
        self.loop = loop
        self.fleet = fleet
        self.admission = admission
        self.orders = orders
        self.broadcast = broadcast
        self.iteration = iteration
        self.answer_status = answer_status
        self.finishing = finishing
        self.teams = teams
        self.ident = ident
        #: The answer to a settings query (:mod:`coordinator.services.settings`); None: none.
        self.settings = settings

    def declare(self) -> None:
        """Subscribe, watch, serve and declare the publishers and the coordinator's token."""
        fleet = self.fleet
        status_key = keys.coord_key(fleet, "status")
        self.loop.subscribe(keys.all_agents_key(fleet, "map"), self.take_delta)
        self.loop.subscribe(keys.all_agents_key(fleet, "status"), self.take_status)
        self.loop.subscribe(keys.all_agents_key(fleet, "report"), self.take_report)
        self.loop.watch(
            keys.alive_pattern(fleet, "agent"), on_join=self.joined, on_drop=self.dropped
        )
        self.loop.serve(keys.coord_key(fleet, "map/snapshot"), self.broadcast.answer_snapshot)
        self.loop.serve(keys.coord_key(fleet, "elevated/snapshot"), self.broadcast.answer_elevated)
        self.loop.serve(status_key, self.answer_status)
        if self.settings is not None:
            self.loop.serve(keys.coord_key(fleet, keys.SETTINGS_TOPIC), self.answer_settings)
        self.bus.publisher(self.broadcast.map_key, "map")
        self.bus.publisher(self.broadcast.elevated_key, "map")
        self.bus.publisher(status_key, "control")
        if self.teams is not None:
            self.teams.declare()
        self.bus.declare_token(keys.alive_key(fleet, "coordinator", self.ident, self.bus.zid))

    def answer_settings(self, request: PendingQuery) -> bytes | None:
        """How this coordinator plans, for the UGVs that may stand in for it."""
        return self.settings

    def joined(self, agent_id: str) -> None:
        """An agent's token appeared; one that had left says so (it rejoins with its state)."""
        record = self.admission.record(agent_id)
        if record.drops and not record.ready and not self.finishing():
            log.info(
                "agent %s is reachable again (it had left %d time(s)); it rejoins when its "
                "status comes",
                agent_id,
                record.drops,
            )

    def dropped(self, agent_id: str) -> None:
        """An agent's last token went: it is not ready, and its goal returns to the pool."""
        record = self.admission.record(agent_id)
        record.ready = False
        if record.epoch < 0:
            return  # never admitted (refused, or gone before its status came)
        record.drops += 1
        goal = self.orders.drop(agent_id)
        if not self.finishing():
            log.info("agent %s left; its goal %s returns to the pool", agent_id, goal)

    def take_delta(self, key: str, payload: bytes) -> None:
        """A map delta: fused if its agent is admitted."""
        delta = codec.decode(payload, MapDelta)
        _sender(key, delta.agent_id)
        self.admission.take_delta(delta)

    def take_status(self, key: str, payload: bytes) -> None:
        """A status: the handshake; the authority the admitted process takes orders from; a
        ready agent whose report is missing gets its order again."""
        status = codec.decode(payload, AgentStatus)
        _sender(key, status.agent_id)
        record = self.admission.take_status(status)
        if record is None:
            return  # refused, or not admitted (yet)
        if self.teams is not None:
            self.teams.epochs.take_status(status)  # number orders above its authority
        if not record.ready:
            return
        self.orders.resend(status, epoch=None if self.teams is None else self.teams.epochs.epoch)

    def take_report(self, key: str, payload: bytes) -> None:
        """A report of the admitted process: its driving, and a report of its iteration."""
        report = codec.decode(payload, Report)
        _sender(key, report.agent_id)
        record = self.admission.records.get(report.agent_id)
        if record is None or report.epoch != record.epoch:
            return
        drive_s = record.take_report(report)
        if drive_s is None:
            return  # a copy of a report already counted
        self.orders.take_report(report, drive_s, self.iteration())


def _sender(key: str, agent_id: str) -> None:
    if keys.parse_agent_key(key).agent_id != agent_id:
        raise ProtocolError(f"message from {agent_id!r} published on {key!r}")
