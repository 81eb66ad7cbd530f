"""The delta-synchronised occupancy map (DESIGN.md "Map sharing"): one type for both ends.

A :class:`MapReplica` joins :class:`~protocol.messages.MapDelta` s from any number of
senders; a :class:`MapWriter` turns a local grid into the numbered deltas and snapshots a
sender publishes. The coordinator fuses every agent's map into one replica; every agent
keeps a replica of the coordinator's broadcasts.

The value of a cell is the join of everything observed there under the order
UNKNOWN < FREE < OCCUPIED: ``max`` on the ROS values -1 < 0 < 100. A join is commutative,
associative and idempotent, so the map is the same whatever order deltas arrive in and
however often they are repeated. Deltas are still applied in per-sender sequence order
within one epoch (one process lifetime of the sender), so that "everything up to seq s of
sender a is in the map" is a fact an owner can wait on. A delta that arrives before its
predecessor is either *held* until the gap is filled (by the missing delta or by a
snapshot answered to a resync query) or reported as a *gap* for the owner to repair with a
snapshot at once; which one is the replica's :data:`GapPolicy`.

What is held is bounded per sender (:data:`MAX_HELD_DELTAS` deltas, :data:`MAX_HELD_CELLS`
cells): a sender that floods deltas past a gap could otherwise grow the owner's memory
without bound. Past either cap the sender's held deltas are dropped and the offer says
``overflow``: the owner asks that sender for a snapshot instead, which carries all of it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Final, Literal

import numpy as np
import numpy.typing as npt

from gridmap.errors import GridMapError, MapMismatchError
from protocol.grid import UNKNOWN, GridGeometry
from protocol.messages import Layer, MapDelta

#: What became of an offered delta.
#:
#: ``applied``: joined (with any held successors it released); ``held``: kept until its
#: predecessors arrive; ``duplicate``: already in the map; ``stale``: from an older epoch
#: of its sender; ``gap``: not joined, a predecessor is missing or a new epoch began
#: without a snapshot (only under the ``"resync"`` policy: ask the sender for a snapshot);
#: ``overflow``: holding it would pass a cap, so it and every held delta of its sender were
#: dropped (only under the ``"hold"`` policy: ask the sender for a snapshot).
Offer = Literal["applied", "held", "duplicate", "stale", "gap", "overflow"]
#: ``"hold"`` keeps early deltas until the gap before them is filled (the coordinator, which
#: resyncs only when a wait runs out); ``"resync"`` drops them and says ``gap`` (an agent,
#: which fetches the coordinator's snapshot at once and never holds).
GapPolicy = Literal["hold", "resync"]
GAP_POLICIES: Final = ("hold", "resync")
#: Most deltas held for one sender: a gap is normally one or two lost deltas, filled within
#: an iteration; 64 deltas is minutes of a vehicle's mapping.
MAX_HELD_DELTAS: Final = 64
#: Most cells held for one sender: 2**20 cells, 5 MiB (4-byte index + 1-byte value each),
#: a 50 m square at 0.05 m; its snapshot is never larger than the whole grid.
MAX_HELD_CELLS: Final = 1 << 20


@dataclass(slots=True)
class _Track:
    """One sender's numbering: its epoch, the next seq expected, deltas held ahead of it."""

    epoch: int
    next_seq: int = 0
    held: dict[int, MapDelta] = field(default_factory=dict)
    held_cells: int = 0

    def keep(self, delta: MapDelta) -> None:
        self.held[delta.seq] = delta
        self.held_cells += int(delta.indices.size)

    def take(self, seq: int) -> MapDelta:
        delta = self.held.pop(seq)
        self.held_cells -= int(delta.indices.size)
        return delta

    def forget_through(self, seq: int) -> None:
        self.held = {s: d for s, d in self.held.items() if s > seq}
        self.held_cells = sum(int(d.indices.size) for d in self.held.values())


class MapReplica:
    """One layer's grid, joined from per-sender ordered deltas and snapshots.

    Args:
        geometry: the grid.
        layer: the layer deltas must be for.
        gaps: what to do with a delta past a gap (:data:`GapPolicy`).
        max_held_deltas: most deltas held per sender (``"hold"`` policy).
        max_held_cells: most cells held per sender, over its held deltas.
    """

    def __init__(
        self,
        geometry: GridGeometry,
        *,
        layer: Layer = "floor",
        gaps: GapPolicy = "hold",
        max_held_deltas: int = MAX_HELD_DELTAS,
        max_held_cells: int = MAX_HELD_CELLS,
    ) -> None:
        if gaps not in GAP_POLICIES:
            raise GridMapError(f"gaps must be one of {GAP_POLICIES}, got {gaps!r}")
        if max_held_deltas < 1 or max_held_cells < 1:
            raise GridMapError(
                f"max_held_deltas and max_held_cells must be >= 1, got {max_held_deltas}, "
                f"{max_held_cells}"
            )
        self.geometry = geometry
        self.layer = layer
        self.gaps = gaps
        self.max_held_deltas = max_held_deltas
        self.max_held_cells = max_held_cells
        self._flat: npt.NDArray[np.int8] = np.full(geometry.size, UNKNOWN, dtype=np.int8)
        self._tracks: dict[str, _Track] = {}
        self._known = False

    @property
    def cells(self) -> npt.NDArray[np.int8]:
        """A read-only (height, width) view of the grid."""
        view = self._flat.reshape(self.geometry.height, self.geometry.width).view()
        view.flags.writeable = False
        return view

    @property
    def any_known(self) -> bool:
        """Whether any cell is known (not UNKNOWN), without reading the grid."""
        return self._known

    def offer(self, delta: MapDelta) -> Offer:
        """Take one delta or snapshot; say what became of it (see :data:`Offer`).

        Raises:
            MapMismatchError: the delta's layer or grid geometry is not this map's.
        """
        self.check(delta)
        track = self._tracks.get(delta.agent_id)
        if track is not None and delta.epoch < track.epoch:
            return "stale"
        if track is None or delta.epoch > track.epoch:
            # A new process for this id: its numbering restarts; what it mapped before stays.
            if self.gaps == "resync" and not delta.snapshot:
                return "gap"
            track = _Track(epoch=delta.epoch)
            self._tracks[delta.agent_id] = track
        if delta.snapshot:
            if delta.seq < track.next_seq:
                return "duplicate"
            self._join(delta)
            track.next_seq = delta.seq + 1
            track.forget_through(delta.seq)
            self._release(track)
            return "applied"
        if delta.seq < track.next_seq or delta.seq in track.held:
            return "duplicate"
        if delta.seq > track.next_seq:
            if self.gaps == "resync":
                return "gap"
            if (
                len(track.held) >= self.max_held_deltas
                or track.held_cells + int(delta.indices.size) > self.max_held_cells
            ):
                track.held.clear()
                track.held_cells = 0
                return "overflow"
            track.keep(delta)
            return "held"
        self._join(delta)
        track.next_seq += 1
        self._release(track)
        return "applied"

    def check(self, delta: MapDelta) -> None:
        """Raise MapMismatchError unless ``delta`` is for this map's layer and grid."""
        if delta.layer != self.layer:
            raise MapMismatchError(
                f"delta is for layer {delta.layer!r}, this map is {self.layer!r}"
            )
        if delta.geometry != self.geometry:
            raise MapMismatchError(
                f"delta grid {delta.geometry} does not match the map grid {self.geometry}"
            )

    def _release(self, track: _Track) -> None:
        while track.next_seq in track.held:
            self._join(track.take(track.next_seq))
            track.next_seq += 1

    def held(self, sender: str | None = None) -> tuple[int, int]:
        """(deltas, cells) held ahead of gaps, for ``sender`` or for every sender."""
        tracks = self._tracks.values() if sender is None else [self._tracks.get(sender)]
        live = [t for t in tracks if t is not None]
        return sum(len(t.held) for t in live), sum(t.held_cells for t in live)

    def _join(self, delta: MapDelta) -> None:
        idx = delta.indices
        if idx.size:
            self._flat[idx] = np.maximum(self._flat[idx], delta.values)
            # Values are UNKNOWN or above, and a join keeps the larger: a known value stays.
            self._known = self._known or bool((delta.values != UNKNOWN).any())

    def fused_through(self, sender: str, epoch: int | None = None) -> int:
        """Highest seq of ``sender`` such that all up to it is joined (-1: none).

        Counts in ``epoch`` if given (-1 if that is not the sender's newest epoch), else in
        the newest epoch seen from the sender.
        """
        track = self._tracks.get(sender)
        if track is None or (epoch is not None and track.epoch != epoch):
            return -1
        return track.next_seq - 1


def changed_flat(new: npt.NDArray[np.int8], old: npt.NDArray[np.int8]) -> npt.NDArray[np.uint32]:
    """Ascending flat indices of the cells where two flat grids of one size differ.

    An int8 grid is compared eight cells at a time as 64-bit words, and the differing cells
    are read from the bytes of the XOR of the few words that differ: one pass over an eighth
    as many elements as a cell-wise compare, whose grid-sized mask and scan cost more than
    the handful of cells a laser scan changes (0.70 ms for the mask and its scan at 1.7 M
    cells, against 0.05 ms for the word compare).
    """
    if new.dtype != np.int8 or old.dtype != np.int8:
        return np.flatnonzero(new != old).astype(np.uint32)
    a = np.ascontiguousarray(new).reshape(-1)
    b = np.ascontiguousarray(old).reshape(-1)
    whole = a.size - a.size % 8
    wa, wb = a[:whole].view(np.uint64), b[:whole].view(np.uint64)
    words = np.flatnonzero(wa != wb)
    # Byte k of word w is cell 8 w + k whatever the byte order: the view reinterprets memory.
    k = np.flatnonzero((wa[words] ^ wb[words]).view(np.uint8))
    cells = (words[k >> 3] << 3) | (k & 7)
    tail = whole + np.flatnonzero(a[whole:] != b[whole:])
    return np.concatenate([cells, tail]).astype(np.uint32)


class MapWriter:
    """The sending end: numbered deltas of a local grid, and snapshots of what was sent.

    Each :meth:`delta` carries the cells that differ from what was sent before and takes
    the next seq; a :meth:`snapshot` carries every known cell as sent, at the last seq, so a
    receiver that missed deltas can catch up with one message.
    """

    def __init__(
        self, sender: str, epoch: int, geometry: GridGeometry, *, layer: Layer = "floor"
    ) -> None:
        self.sender = sender
        self.epoch = epoch
        self.geometry = geometry
        self.layer = layer
        self.seq = -1
        self._sent: npt.NDArray[np.int8] = np.full(geometry.size, UNKNOWN, dtype=np.int8)

    @property
    def cells(self) -> npt.NDArray[np.int8]:
        """A read-only (height, width) view of the grid as sent."""
        view = self._sent.reshape(self.geometry.height, self.geometry.width).view()
        view.flags.writeable = False
        return view

    def delta(self, cells: npt.NDArray[np.int8], stamp_s: float = 0.0) -> MapDelta:
        """The next delta: every cell of ``cells`` (any shape of the grid's size) that changed."""
        flat = cells.reshape(-1)
        if flat.size != self.geometry.size:
            raise MapMismatchError(
                f"a grid of {flat.size} cells is not the writer's {self.geometry.size}"
            )
        idx = changed_flat(flat, self._sent)
        values = flat[idx]  # a gather: a new array, not a view of the caller's grid
        self.seq += 1
        self._sent[idx] = values
        return self._message(idx, values, stamp_s, snapshot=False)

    def snapshot(self) -> MapDelta | None:
        """Every known cell as sent, at the last seq; None before the first delta."""
        if self.seq < 0:
            return None
        idx = np.flatnonzero(self._sent != UNKNOWN).astype(np.uint32)
        return self._message(idx, self._sent[idx], 0.0, snapshot=True)

    def _message(
        self,
        idx: npt.NDArray[np.uint32],
        values: npt.NDArray[np.int8],
        stamp_s: float,
        *,
        snapshot: bool,
    ) -> MapDelta:
        return MapDelta(
            agent_id=self.sender,
            epoch=self.epoch,
            seq=self.seq,
            layer=self.layer,
            geometry=self.geometry,
            indices=idx,
            values=values,
            stamp_s=stamp_s,
            snapshot=snapshot,
        )
