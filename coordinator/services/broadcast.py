"""The fused map as the coordinator broadcasts it: what plans are made on.

Each iteration the coordinator sends the agents a delta from the map as last broadcast to
the fused map (the floor and, in fleets with MAVs, the elevated layer: Dewan et al. 2013
§III-B). The map as broadcast is also what a resyncing agent gets as a snapshot, so that it
plans on exactly the map the coordinator planned on, and it tells which cells each
iteration found free (a run's time series).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gridmap.layered import LayeredReplica
from gridmap.replica import MapWriter
from protocol import codec, keys
from protocol.grid import FREE, GridGeometry
from protocol.port import BusPort, PendingQuery

__all__ = ["MapBroadcast"]


class MapBroadcast:
    """Broadcasts the fused map's changes and answers snapshot queries with what was sent.

    Args:
        bus: the coordinator's bus.
        fleet: the fleet (for the map keys).
        epoch: the coordinator's epoch (the broadcast maps' writer epoch).
        geometry: the maps' geometry.
        fusion: the fused map (floor and elevated layers).
        sender: the broadcasts' sender id: the coordinator's issuer (a stand-in's UGV id).
    """

    def __init__(
        self,
        *,
        bus: BusPort,
        fleet: str,
        epoch: int,
        geometry: GridGeometry,
        fusion: LayeredReplica,
        sender: str = keys.COORD_ID,
    ) -> None:
        self.bus = bus
        self.fusion = fusion
        #: The floor as broadcast, which plans are made on.
        self.floor = MapWriter(sender, epoch, geometry)
        #: The elevated layer as broadcast (MAVs' depth and sonar, Dewan et al. 2013 §III-B).
        self.elevated = MapWriter(sender, epoch, geometry, layer="elevated")
        #: The floor cells each map state found free (one entry per iteration's map).
        self.newly_free: list[npt.NDArray[np.uint32]] = []
        self.map_key = keys.coord_key(fleet, "map")
        self.elevated_key = keys.coord_key(fleet, "elevated")

    def send(self, *, log_free: bool, map_states: int) -> None:
        """Broadcast what changed in the fused map since the last broadcast.

        Args:
            log_free: record the cells this broadcast found free in :attr:`newly_free`.
            map_states: how many map states the run has had (one per iteration, and one
                before the first); a broadcast when ``newly_free`` already has that many
                belongs to the same state (the same iteration planned again).
        """
        delta = self.floor.delta(self.fusion.cells)
        self.bus.put(self.map_key, codec.encode(delta), "map")
        elevated = self.fusion.layer("elevated")
        if self.elevated.seq >= 0 or elevated.any_known:
            # Only fleets with MAVs have an elevated layer to share; UGV-only runs send none.
            up = self.elevated.delta(elevated.cells)
            self.bus.put(self.elevated_key, codec.encode(up), "map")
        if log_free:
            # A cell only rises in UNKNOWN < FREE < OCCUPIED: FREE in a delta was UNKNOWN.
            fresh = delta.indices[delta.values == FREE]
            if len(self.newly_free) < map_states:
                self.newly_free.append(fresh)
            else:  # the same iteration planned again (a MAV came back): one map state
                self.newly_free[-1] = np.sort(np.concatenate([self.newly_free[-1], fresh]))

    def answer_snapshot(self, request: PendingQuery) -> bytes | None:
        """The floor as last broadcast; nothing before the first broadcast (which is one)."""
        # So that an agent that resyncs plans on exactly the map the coordinator planned on.
        snap = self.floor.snapshot()
        return None if snap is None else codec.encode(snap)

    def answer_elevated(self, request: PendingQuery) -> bytes | None:
        """The elevated layer as last broadcast, if it was."""
        snap = self.elevated.snapshot()
        return None if snap is None else codec.encode(snap)
