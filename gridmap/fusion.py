"""Fusion of agents' map deltas into the global occupancy grid (DESIGN.md "Map sharing").

The fused value of a cell is the join of everything observed there under the order
UNKNOWN < FREE < OCCUPIED: ``max`` on the ROS values -1 < 0 < 100. A join is commutative,
associative and idempotent, so the global map is the same whatever order deltas arrive in
and however often they are repeated. Deltas are still applied in per-agent sequence order,
so that "everything up to seq s of agent a is in the map" is a fact the coordinator can
wait on; a delta that arrives early is held until the gap before it is filled, by the
missing delta itself or by a snapshot answered to a resync query.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from gridmap.errors import MapMismatchError
from protocol.grid import UNKNOWN, GridGeometry
from protocol.messages import MapDelta

FuseOutcome = Literal["applied", "held", "duplicate", "stale-epoch"]


@dataclass(slots=True)
class _AgentTrack:
    epoch: int
    next_seq: int = 0
    held: dict[int, MapDelta] = field(default_factory=dict)


class MapFusion:
    """The global grid of one layer, fused from per-agent ordered deltas."""

    def __init__(self, geometry: GridGeometry, layer: str = "floor") -> None:
        self.geometry = geometry
        self.layer = layer
        self._flat: npt.NDArray[np.int8] = np.full(geometry.size, UNKNOWN, dtype=np.int8)
        self._changed: npt.NDArray[np.bool_] = np.zeros(geometry.size, dtype=bool)
        self._agents: dict[str, _AgentTrack] = {}
        self.cells_applied = 0

    @property
    def cells(self) -> npt.NDArray[np.int8]:
        """A read-only (height, width) view of the fused grid."""
        view = self._flat.reshape(self.geometry.height, self.geometry.width).view()
        view.flags.writeable = False
        return view

    def offer(self, delta: MapDelta) -> FuseOutcome:
        """Take one delta; apply it now, hold it for a missing predecessor, or drop it.

        Raises:
            MapMismatchError: the delta's layer or grid geometry is not this map's.
        """
        if delta.layer != self.layer:
            raise MapMismatchError(
                f"delta is for layer {delta.layer!r}, this map is {self.layer!r}"
            )
        if delta.geometry != self.geometry:
            raise MapMismatchError(
                f"delta grid {delta.geometry} does not match the map grid {self.geometry}"
            )
        track = self._agents.get(delta.agent_id)
        if track is None or delta.epoch > track.epoch:
            # A new process for this id: its numbering restarts; what it mapped before stays.
            track = _AgentTrack(epoch=delta.epoch)
            self._agents[delta.agent_id] = track
        elif delta.epoch < track.epoch:
            return "stale-epoch"
        if delta.snapshot:
            if delta.seq < track.next_seq:
                return "duplicate"
            self._apply(delta)
            track.next_seq = delta.seq + 1
            track.held = {s: d for s, d in track.held.items() if s > delta.seq}
            self._release(track)
            return "applied"
        if delta.seq < track.next_seq or delta.seq in track.held:
            return "duplicate"
        if delta.seq > track.next_seq:
            track.held[delta.seq] = delta
            return "held"
        self._apply(delta)
        track.next_seq += 1
        self._release(track)
        return "applied"

    def _release(self, track: _AgentTrack) -> None:
        while track.next_seq in track.held:
            self._apply(track.held.pop(track.next_seq))
            track.next_seq += 1

    def _apply(self, delta: MapDelta) -> None:
        idx = delta.indices
        if idx.size == 0:
            return
        current = self._flat[idx]
        joined = np.maximum(current, delta.values)
        self._flat[idx] = joined
        self._changed[idx[joined != current]] = True
        self.cells_applied += idx.size

    def fused_through(self, agent_id: str, epoch: int) -> int:
        """Highest seq of ``agent_id``'s ``epoch`` such that all up to it is fused (-1: none)."""
        track = self._agents.get(agent_id)
        if track is None or track.epoch != epoch:
            return -1
        return track.next_seq - 1

    def gaps(self) -> dict[str, int]:
        """Agents holding deltas behind a missing one, with the first missing seq."""
        return {a: t.next_seq for a, t in self._agents.items() if t.held}

    def epoch_of(self, agent_id: str) -> int | None:
        """The newest epoch seen from ``agent_id``."""
        track = self._agents.get(agent_id)
        return None if track is None else track.epoch

    def take_changes(self) -> tuple[npt.NDArray[np.uint32], npt.NDArray[np.int8]]:
        """Cells changed since the last call, as (sorted flat indices, values)."""
        idx = np.flatnonzero(self._changed).astype(np.uint32)
        self._changed[:] = False
        return idx, self._flat[idx].copy()

    def snapshot(self) -> tuple[npt.NDArray[np.uint32], npt.NDArray[np.int8]]:
        """Every known cell, as (sorted flat indices, values)."""
        idx = np.flatnonzero(self._flat != UNKNOWN).astype(np.uint32)
        return idx, self._flat[idx].copy()
