"""The coordinator service's owner loop against a bus that fails, without Zenoh."""

from __future__ import annotations

from typing import cast

import numpy as np

from coordinator.allocation import NearestAllocator
from coordinator.services.exploration import AgentRecord, CoordinatorConfig, ExplorationCoordinator
from protocol import codec
from protocol.bus import Bus
from protocol.errors import BusError
from protocol.grid import GridGeometry
from protocol.messages import MapDelta

GEOMETRY = GridGeometry(width=4, height=4, resolution_m=0.5)


class _QueryBus:
    """Answers every query with ``replies``, or raises ``error`` (a link outage)."""

    def __init__(self, replies: list[bytes], error: BusError | None = None) -> None:
        self.replies = replies
        self.error = error
        self.queries: list[str] = []

    def query(
        self, selector: str, *, payload: bytes | None = None, timeout_s: float
    ) -> list[bytes]:
        self.queries.append(selector)
        if self.error is not None:
            raise self.error
        return self.replies


def _coordinator(bus: _QueryBus) -> ExplorationCoordinator:
    config = CoordinatorConfig(fleet="f", map_wait_s=0.05)
    coord = ExplorationCoordinator(cast(Bus, bus), config, GEOMETRY, NearestAllocator())
    coord.agents["u1"] = AgentRecord(agent_id="u1", epoch=3, zids={"z"})
    return coord


def _delta(*, snapshot: bool, agent_id: str = "u1") -> MapDelta:
    return MapDelta(
        agent_id=agent_id,
        epoch=3,
        seq=0,
        layer="floor",
        geometry=GEOMETRY,
        indices=np.array([2, 5], dtype=np.uint32),
        values=np.array([0, 100], dtype=np.int8),
        snapshot=snapshot,
    )


def test_failed_resync_query_does_not_escape_the_loop() -> None:
    """A resync query that fails (link outage) is logged; the wait returns, the map is unchanged."""
    bus = _QueryBus([], BusError("session closed"))
    coord = _coordinator(bus)
    coord._await_maps({"u1": (3, 0)})
    assert bus.queries == ["tandem/f/agent/u1/map/resync"]
    assert coord.fusion.fused_through("u1", 3) == -1
    assert (coord.fusion.cells == -1).all()


def test_resync_answer_that_is_not_a_snapshot_is_rejected() -> None:
    """A delta, another agent's snapshot or garbage answering a resync is counted, not fused."""
    replies = [
        codec.encode(_delta(snapshot=False)),
        codec.encode(_delta(snapshot=True, agent_id="u2")),
        b"\xc1 garbage",
    ]
    coord = _coordinator(_QueryBus(replies))
    coord._await_maps({"u1": (3, 0)})
    assert coord.fusion.fused_through("u1", 3) == -1
    assert (coord.fusion.cells == -1).all()
    assert coord.rejected == {"ProtocolError": 2, "DecodeError": 1}


def test_resync_snapshot_fills_the_gap() -> None:
    """The agent's snapshot answering a resync is fused through its seq."""
    coord = _coordinator(_QueryBus([codec.encode(_delta(snapshot=True))]))
    coord._await_maps({"u1": (3, 0)})
    assert coord.fusion.fused_through("u1", 3) == 0
    assert coord.fusion.cells.flat[5] == 100
