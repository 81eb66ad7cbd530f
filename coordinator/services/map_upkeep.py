"""Keeping the fused map complete: waiting for announced deltas, resyncing by query.

Agents announce how far their map has gone (``last_map_seq`` in reports and statuses); the
deltas may still be on their way (a report can overtake the delta it announces), or lost
(a partition, a put before the coordinator listened, deltas dropped past the held cap).
What does not come in time is fetched as the agent's own snapshot, by a query on its
resync key; snapshots are joined like deltas, so asking too often costs only the query.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable

from coordinator.services.admission import AgentRecord
from gridmap.layered import LayeredReplica
from gridmap.replica import MapReplica
from protocol import codec, keys
from protocol.errors import BusError, ProtocolError
from protocol.loop import OwnerLoop
from protocol.messages import MapDelta

__all__ = ["MapUpkeep"]

log = logging.getLogger(__name__)

#: (epoch, seq): everything up to ``seq`` of that process of an agent.
Wanted = dict[str, tuple[int, int]]


class MapUpkeep:
    """Waits for and fetches the agents' map deltas into the fused map.

    Args:
        loop: the coordinator's owner loop (its bus, pump and rejections).
        fusion: the fused map.
        fleet: the fleet (for the resync keys).
        wait_s: how long announced deltas are waited for, and a resync query lasts.
        alive: whether an agent's admitted process is present.
        resync_due: agents whose map must be fetched whatever their numbers say.
    """

    def __init__(
        self,
        *,
        loop: OwnerLoop,
        fusion: MapReplica | LayeredReplica,
        fleet: str,
        wait_s: float,
        alive: Callable[[str], bool],
        resync_due: set[str],
    ) -> None:
        self.loop = loop
        self.fusion = fusion
        self.fleet = fleet
        self.wait_s = wait_s
        self.alive = alive
        self.resync_due = resync_due

    def maps_in(self, wanted: Wanted) -> bool:
        """Whether everything wanted of every present agent is fused."""
        return all(
            self.fusion.fused_through(agent, epoch) >= seq
            for agent, (epoch, seq) in wanted.items()
            if self.alive(agent)
        )

    def await_maps(self, wanted: Wanted, *, joining: bool = False) -> None:
        """Wait for announced deltas; resync from the agent itself if they do not come.

        When ``joining``, an agent whose announced map is not in yet is asked at once: a
        joining agent is idle, so nothing it sent is still on its way; it was put before
        this coordinator listened (it started first, or this coordinator is a restart).
        """
        if joining:
            for agent, (epoch, seq) in sorted(wanted.items()):
                if self.fusion.fused_through(agent, epoch) < seq and self.alive(agent):
                    self.resync(agent, (epoch, seq))
        if self.loop.pump(lambda: self.maps_in(wanted), self.wait_s):
            return
        for agent, (epoch, seq) in wanted.items():
            if self.fusion.fused_through(agent, epoch) >= seq or not self.alive(agent):
                continue
            self.resync(agent, (epoch, seq))

    def resync(self, agent: str, want: tuple[int, int]) -> None:
        """Fuse the snapshot of ``agent``'s own map, asked for by a query."""
        epoch, seq = want
        log.info(
            "resyncing the map of %s (fused %d, wants %d)",
            agent,
            self.fusion.fused_through(agent, epoch),
            seq,
        )
        self.resync_due.discard(agent)
        key = keys.agent_resync_key(self.fleet, agent)
        try:
            replies = self.loop.bus.query(key, timeout_s=self.wait_s)
        except BusError as exc:  # a link outage: the next iteration's wait retries
            log.warning("resync query to %s failed: %s", agent, exc)
            return
        for payload in replies:
            try:
                delta = codec.decode(payload, MapDelta)
                if delta.agent_id != agent or not delta.snapshot:
                    raise ProtocolError(f"bad resync answer from {agent}")
                if delta.epoch == epoch:  # another process with this id may answer too
                    self.fusion.offer(delta)
            except self.loop.rejects as exc:
                self.loop.reject(exc, key)

    def catch_up(self, records: Iterable[AgentRecord]) -> None:
        """Resync the agents whose announced map is not all in (lost or dropped deltas)."""
        for record in records:
            fused = self.fusion.fused_through(record.agent_id, record.epoch)
            if fused < record.last_map_seq or record.agent_id in self.resync_due:
                self.resync(record.agent_id, (record.epoch, record.last_map_seq))
