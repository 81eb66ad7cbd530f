"""A tracking robot's record on the wire: its motion primitives and the targets they sense.

In the peer-to-peer local tracking algorithm (thesis ch. 3; Sung et al. 1706.02245) every
robot floods its *record* to the robots within 3 h hops; a
:class:`~protocol.messages.TrackRound` carries records as opaque bytes, and each record is
the codec payload of one :class:`TrackRecord`. A record that does not decode, or that
breaks the rules below, is refused by the decoder with a ``FieldError`` (or
``OversizedError``) like any other message.

The robot's part of the sensing graph (thesis ch. 3.3) travels as flat arrays: primitive
k has id ``primitive_ids[k]`` and robot-edge weight ``robot_weights[k]`` (a_{r,p}, the
BOTTLENECK packing row), and senses the next ``edge_counts[k]`` entries of
``edge_targets`` with weights ``edge_weights`` (c_{i,m}^j of Eq. 3.2). Ids are integers
>= 0, primitive ids strictly increasing, each primitive's targets strictly increasing,
every weight finite and > 0: the rules of ``coordinator.tracking.model``, so a record that
decodes is a valid robot. Floats travel as exact little-endian doubles.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar, Final

import numpy as np
import numpy.typing as npt

from protocol.errors import FieldError, OversizedError

__all__ = ["MAX_RECORD_EDGES", "MAX_RECORD_PRIMITIVES", "TrackRecord"]

#: Most primitives one record holds, and most sensing edges over all its primitives.
MAX_RECORD_PRIMITIVES: Final = 65_536
MAX_RECORD_EDGES: Final = 1_000_000

#: One primitive as plain data: (primitive id, robot weight, ((target id, weight), ...)).
PrimitiveEntry = tuple[int, float, tuple[tuple[int, float], ...]]

_ARRAYS: Final = ("primitive_ids", "robot_weights", "edge_counts", "edge_targets", "edge_weights")


def _one_dim(name: str, values: npt.NDArray[np.generic], dtype: type[np.generic]) -> None:
    want = np.dtype(dtype).name
    if not isinstance(values, np.ndarray):
        raise FieldError(f"TrackRecord.{name} must be a 1-D {want} array, got {type(values)}")
    if values.dtype != dtype or values.ndim != 1:
        raise FieldError(
            f"TrackRecord.{name} must be a 1-D {want} array, got {values.ndim}-D {values.dtype}"
        )


def _positive(name: str, values: npt.NDArray[np.float64]) -> None:
    if not bool(np.all(np.isfinite(values) & (values > 0))):
        raise FieldError(f"TrackRecord.{name} must be finite and > 0, got {values.tolist()}")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class TrackRecord:
    """What one robot knows about itself: its primitives and their sensing edges.

    Attributes:
        robot_id: The robot's id (>= 0).
        primitive_ids: Global primitive ids, strictly increasing (at least one).
        robot_weights: a_{r,p} per primitive, finite and > 0.
        edge_counts: Number of sensing edges of each primitive.
        edge_targets: Target ids, primitive by primitive, each primitive's increasing.
        edge_weights: Sensing weight c > 0 of each edge.
    """

    robot_id: int
    primitive_ids: npt.NDArray[np.int64]
    robot_weights: npt.NDArray[np.float64]
    edge_counts: npt.NDArray[np.uint32]
    edge_targets: npt.NDArray[np.int64]
    edge_weights: npt.NDArray[np.float64]

    ARRAY_DTYPES: ClassVar[dict[str, str]] = {
        "primitive_ids": "<i8",
        "robot_weights": "<f8",
        "edge_counts": "<u4",
        "edge_targets": "<i8",
        "edge_weights": "<f8",
    }

    def __post_init__(self) -> None:
        if isinstance(self.robot_id, bool) or self.robot_id < 0:
            raise FieldError(f"TrackRecord.robot_id must be an integer >= 0, got {self.robot_id}")
        _one_dim("primitive_ids", self.primitive_ids, np.int64)
        _one_dim("robot_weights", self.robot_weights, np.float64)
        _one_dim("edge_counts", self.edge_counts, np.uint32)
        _one_dim("edge_targets", self.edge_targets, np.int64)
        _one_dim("edge_weights", self.edge_weights, np.float64)
        n = self.primitive_ids.size
        if n > MAX_RECORD_PRIMITIVES:
            raise OversizedError(f"a TrackRecord holds at most {MAX_RECORD_PRIMITIVES} primitives")
        if n == 0:
            raise FieldError("TrackRecord.primitive_ids is empty; a robot has at least one")
        if self.robot_weights.size != n or self.edge_counts.size != n:
            raise FieldError(
                f"TrackRecord has {n} primitive ids, {self.robot_weights.size} robot weights "
                f"and {self.edge_counts.size} edge counts; give one of each per primitive"
            )
        edges = int(self.edge_counts.sum(dtype=np.uint64))
        if edges > MAX_RECORD_EDGES:
            raise OversizedError(f"a TrackRecord holds at most {MAX_RECORD_EDGES} sensing edges")
        if self.edge_targets.size != edges or self.edge_weights.size != edges:
            raise FieldError(
                f"TrackRecord.edge_counts add up to {edges} edges, but there are "
                f"{self.edge_targets.size} edge targets and {self.edge_weights.size} edge weights"
            )
        ids = self.primitive_ids
        if int(ids.min()) < 0 or not bool(np.all(ids[1:] > ids[:-1])):
            raise FieldError(
                "TrackRecord.primitive_ids must be >= 0 and strictly increasing (sorted, no "
                f"repeats), got {ids.tolist()}"
            )
        _positive("robot_weights", self.robot_weights)
        targets = self.edge_targets
        if edges:
            if int(targets.min()) < 0:
                raise FieldError(f"TrackRecord.edge_targets must be >= 0, got {targets.tolist()}")
            owner = np.repeat(np.arange(n), self.edge_counts.astype(np.intp))
            same = owner[1:] == owner[:-1]
            if not bool(np.all((targets[1:] > targets[:-1]) | ~same)):
                raise FieldError(
                    "TrackRecord.edge_targets must be strictly increasing within each primitive "
                    "(sorted, no repeated target)"
                )
            _positive("edge_weights", self.edge_weights)

    @staticmethod
    def pack(robot_id: int, primitives: Sequence[PrimitiveEntry]) -> TrackRecord:
        """A record from plain data: (primitive id, robot weight, ((target, weight), ...))."""
        edges = [e for _, _, sensing in primitives for e in sensing]
        try:
            return TrackRecord(
                robot_id=robot_id,
                primitive_ids=np.array([p for p, _, _ in primitives], dtype=np.int64),
                robot_weights=np.array([a for _, a, _ in primitives], dtype=np.float64),
                edge_counts=np.array([len(s) for _, _, s in primitives], dtype=np.uint32),
                edge_targets=np.array([t for t, _ in edges], dtype=np.int64),
                edge_weights=np.array([c for _, c in edges], dtype=np.float64),
            )
        except OverflowError as exc:
            raise FieldError(f"TrackRecord ids must fit in 64 bits: {exc}") from exc

    def primitives(self) -> tuple[PrimitiveEntry, ...]:
        """The inverse of ``pack``: every primitive as plain Python data."""
        ends = np.cumsum(self.edge_counts, dtype=np.int64).tolist()
        starts = [0, *ends[:-1]]
        targets, weights = self.edge_targets.tolist(), self.edge_weights.tolist()
        return tuple(
            (p, a, tuple(zip(targets[lo:hi], weights[lo:hi], strict=True)))
            for p, a, lo, hi in zip(
                self.primitive_ids.tolist(), self.robot_weights.tolist(), starts, ends, strict=True
            )
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TrackRecord):
            return NotImplemented
        return self.robot_id == other.robot_id and all(
            np.array_equal(getattr(self, name), getattr(other, name)) for name in _ARRAYS
        )

    __hash__ = None  # type: ignore[assignment]  # holds arrays: not hashable
