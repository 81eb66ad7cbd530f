"""The peer-to-peer local tracking algorithm's rounds (thesis ch. 3; Sung et al. 1706.02245)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar, Final

import numpy as np
import numpy.typing as npt

from protocol.errors import FieldError, OversizedError
from protocol.messages._checks import check_id

#: Most records one tracking round carries, and most bytes of record data.
MAX_TRACK_RECORDS: Final = 100_000
MAX_TRACK_BYTES: Final = 64 * 1024 * 1024


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class TrackRound:
    """One synchronous round of the peer-to-peer local tracking algorithm (thesis ch. 3).

    At round ``round_index`` of planning step ``step``, ``agent_id`` sends the per-robot
    records it knows. The records are opaque bytes: record k belongs to robot
    ``record_ids[k]`` and is the next ``lengths[k]`` bytes of ``blob``. ``stalled`` marks a
    re-send by a robot still waiting for a round; receivers answer with their latest rounds.
    """

    agent_id: str
    step: int
    round_index: int
    record_ids: tuple[str, ...] = ()
    lengths: npt.NDArray[np.uint32] = field(default_factory=lambda: np.zeros(0, dtype=np.uint32))
    blob: npt.NDArray[np.uint8] = field(default_factory=lambda: np.zeros(0, dtype=np.uint8))
    stalled: bool = False

    ARRAY_DTYPES: ClassVar[dict[str, str]] = {"lengths": "<u4", "blob": "u1"}

    def __post_init__(self) -> None:
        check_id(self.agent_id)
        if self.step < 0 or self.round_index < 0:
            raise FieldError(
                f"step and round_index must be >= 0, got {self.step}, {self.round_index}"
            )
        for rid in self.record_ids:
            check_id(rid)
        if len(set(self.record_ids)) != len(self.record_ids):
            raise FieldError("record_ids must not repeat a robot id")
        lengths, blob = self.lengths, self.blob
        if lengths.dtype != np.uint32 or blob.dtype != np.uint8:
            raise FieldError(
                f"lengths must be uint32 and blob uint8, got {lengths.dtype}, {blob.dtype}"
            )
        if lengths.ndim != 1 or blob.ndim != 1:
            raise FieldError("lengths and blob must be 1-D arrays")
        if len(self.record_ids) > MAX_TRACK_RECORDS or blob.size > MAX_TRACK_BYTES:
            raise OversizedError(
                f"a round holds at most {MAX_TRACK_RECORDS} records and {MAX_TRACK_BYTES} bytes"
            )
        if lengths.size != len(self.record_ids):
            raise FieldError(
                f"lengths has {lengths.size} entries for {len(self.record_ids)} record ids"
            )
        if int(lengths.sum(dtype=np.uint64)) != blob.size:
            raise FieldError(
                f"lengths add up to {int(lengths.sum(dtype=np.uint64))} bytes, blob has {blob.size}"
            )

    @staticmethod
    def pack(
        agent_id: str,
        step: int,
        round_index: int,
        records: Mapping[str, bytes],
        *,
        stalled: bool = False,
    ) -> TrackRound:
        """Build a round from records keyed by robot id (sorted by id on the wire)."""
        ids = tuple(sorted(records))
        chunks = [records[i] for i in ids]
        return TrackRound(
            agent_id=agent_id,
            step=step,
            round_index=round_index,
            record_ids=ids,
            lengths=np.array([len(c) for c in chunks], dtype=np.uint32),
            blob=np.frombuffer(b"".join(chunks), dtype=np.uint8),
            stalled=stalled,
        )

    def records(self) -> dict[str, bytes]:
        """The records keyed by robot id."""
        raw = self.blob.tobytes()
        ends = np.cumsum(self.lengths, dtype=np.uint64).tolist()
        starts = [0, *ends][:-1]
        return {
            rid: raw[int(a) : int(b)]
            for rid, a, b in zip(self.record_ids, starts, ends, strict=True)
        }

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TrackRound):
            return NotImplemented
        return (
            (self.agent_id, self.step, self.round_index, self.record_ids, self.stalled)
            == (other.agent_id, other.step, other.round_index, other.record_ids, other.stalled)
            and np.array_equal(self.lengths, other.lengths)
            and np.array_equal(self.blob, other.blob)
        )

    __hash__ = None  # type: ignore[assignment]  # holds arrays: not hashable
