"""Standing in for recorded agents, so that a fresh coordinator admits a replay.

A coordinator plans only for agents it has admitted (coordinator/services/admission.py): an
agent's status counts once a liveliness token of the agent's id and session is held, and a
map that comes with a gap is fetched by a resync query to the agent. A replay publishes what
the agents sent, but the agents are gone, so :class:`StandIns` does the rest of their part
on the replay's session: it holds a token for every recorded (agent id, session) and
answers each agent's resync key with the snapshot of what the replay has published of that
agent's map so far (what the agent itself would answer: every cell it sent, at its last
seq). Queries are answered by the replay's own thread (:meth:`answer`), between puts.
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from gridmap.errors import GridMapError
from gridmap.replica import MapReplica
from protocol import codec, keys
from protocol.errors import BusError, ProtocolError
from protocol.grid import UNKNOWN
from protocol.messages import AgentStatus, MapDelta
from protocol.port import Inbox, PendingQuery
from recording.reader import Recording
from recording.topics import replay_key

__all__ = ["StandInBus", "StandIns", "is_agent_key", "recorded_agents"]

log = logging.getLogger(__name__)


def is_agent_key(key: str) -> bool:
    """Whether ``key`` is one of an agent's own streams (``tandem/<fleet>/agent/...``)."""
    parts = key.split("/")
    return len(parts) >= 4 and parts[0] == keys.ROOT and parts[2] == "agent"


def recorded_agents(recording: Recording) -> dict[tuple[str, str], set[str]]:
    """Every (fleet, agent id) whose status was recorded, with the sessions it ran in."""
    out: dict[tuple[str, str], set[str]] = {}
    for message in recording.messages:
        if not message.key.endswith("/status") or not is_agent_key(message.key):
            continue
        try:
            status = codec.decode(message.payload, AgentStatus)
        except ProtocolError:
            continue  # recorded as it came; the coordinator will reject it too
        fleet = message.key.split("/")[1]
        zids = out.setdefault((fleet, status.agent_id), set())
        if status.zid:
            zids.add(status.zid)
    return out


class StandInBus(Protocol):
    """The part of :class:`protocol.bus.Bus` stand-ins use."""

    def declare_token(self, key: str) -> None:
        """Hold a liveliness token until the session closes."""

    def serve(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        """Push every query on ``key_expr`` to ``inbox``."""


@dataclass(slots=True)
class _Agent:
    agent_id: str
    replica: MapReplica | None = None
    epoch: int = -1


class StandIns:
    """Tokens and resync answers of a recording's agents, on a replay's session.

    Args:
        bus: the replay's open session (tokens are held until it closes).
        recording: the recording whose agents are stood in for.
        fleet: the fleet the replay publishes on (None: the recorded one).
    """

    def __init__(self, bus: StandInBus, recording: Recording, *, fleet: str | None = None) -> None:
        self.inbox = Inbox()
        self.answered = 0
        self.rejected: Counter[str] = Counter()
        self._agents: dict[str, _Agent] = {}  # by the agent's map key, as replayed
        for (recorded_fleet, agent_id), zids in sorted(recorded_agents(recording).items()):
            on = recorded_fleet if fleet is None else keys.check_chunk(fleet, "fleet")
            for zid in sorted(zids):
                bus.declare_token(keys.alive_key(on, "agent", agent_id, zid))
            map_key = keys.agent_key(on, agent_id, "map")
            self._agents[map_key] = _Agent(agent_id)
            bus.serve(keys.agent_resync_key(on, agent_id), self.inbox, map_key)

    def sent(self, key: str, payload: bytes) -> None:
        """Note a payload the replay put on ``key`` (an agent's map delta is kept)."""
        agent = self._agents.get(replay_key(key))
        if agent is None:
            return
        try:
            delta = codec.decode(payload, MapDelta)
            if delta.epoch != agent.epoch or agent.replica is None:
                if delta.epoch < agent.epoch:
                    return  # an older process of this id: the coordinator drops it too
                agent.replica = MapReplica(delta.geometry, layer=delta.layer)
                agent.epoch = delta.epoch
            agent.replica.offer(delta)
        except (ProtocolError, GridMapError) as exc:
            self.rejected[type(exc).__name__] += 1

    def answer(self) -> None:
        """Answer the resync queries that are waiting."""
        for envelope in self.inbox.drain():
            if envelope.query is not None:
                self._answer(envelope.tag, envelope.query)

    def _answer(self, map_key: str, query: PendingQuery) -> None:
        agent = self._agents[map_key]
        try:
            snapshot = self._snapshot(agent)
            if snapshot is not None:
                query.reply(codec.encode(snapshot))
                self.answered += 1
        except BusError as exc:  # the querier gave up, or the session is closing
            log.info("replay: a resync query of %s was not answered: %s", agent.agent_id, exc)
        finally:
            query.close()

    @staticmethod
    def _snapshot(agent: _Agent) -> MapDelta | None:
        replica = agent.replica
        if replica is None:
            return None  # nothing published yet: an agent answers nothing then either
        seq = replica.fused_through(agent.agent_id, agent.epoch)
        if seq < 0:
            return None
        cells = replica.cells
        idx = np.flatnonzero(cells.ravel() != UNKNOWN).astype(np.uint32)
        return MapDelta(
            agent_id=agent.agent_id,
            epoch=agent.epoch,
            seq=seq,
            layer=replica.layer,
            geometry=replica.geometry,
            indices=idx,
            values=cells.ravel()[idx].copy(),
            snapshot=True,
        )
