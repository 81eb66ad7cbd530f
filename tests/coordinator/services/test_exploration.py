"""The coordinator service's owner loop against a fake bus port, without Zenoh."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from coordinator.allocation import NearestAllocator
from coordinator.services.exploration import AgentRecord, CoordinatorConfig, ExplorationCoordinator
from protocol import codec
from protocol.errors import BusError
from protocol.grid import GridGeometry
from protocol.messages import AgentStatus, MapDelta
from tests.protocol.fake_port import FakePort

GEOMETRY = GridGeometry(width=4, height=4, resolution_m=0.5)
ALIVE_U1 = "tandem/f/alive/agent/u1/z"


def _replies(replies: list[bytes], error: BusError | None = None) -> Callable[[str], list[bytes]]:
    def answer(selector: str) -> list[bytes]:
        if error is not None:
            raise error
        return replies

    return answer


def _coordinator(port: FakePort) -> ExplorationCoordinator:
    config = CoordinatorConfig(fleet="f", map_wait_s=0.05)
    coord = ExplorationCoordinator(port, config, GEOMETRY, NearestAllocator())
    coord.agents["u1"] = AgentRecord(agent_id="u1", epoch=3)
    coord.loop.presence.join("u1", "z")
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
    port = FakePort(answer=_replies([], BusError("session closed")))
    coord = _coordinator(port)
    coord._await_maps({"u1": (3, 0)})
    assert port.queries == ["tandem/f/agent/u1/map/resync"]
    assert coord.fusion.fused_through("u1", 3) == -1
    assert (coord.fusion.cells == -1).all()


def test_resync_answer_that_is_not_a_snapshot_is_rejected() -> None:
    """A delta, another agent's snapshot or garbage answering a resync is counted, not fused."""
    replies = [
        codec.encode(_delta(snapshot=False)),
        codec.encode(_delta(snapshot=True, agent_id="u2")),
        b"\xc1 garbage",
    ]
    coord = _coordinator(FakePort(answer=_replies(replies)))
    coord._await_maps({"u1": (3, 0)})
    assert coord.fusion.fused_through("u1", 3) == -1
    assert (coord.fusion.cells == -1).all()
    assert coord.rejected == {"ProtocolError": 2, "DecodeError": 1}


def test_resync_snapshot_fills_the_gap() -> None:
    """The agent's snapshot answering a resync is fused through its seq."""
    coord = _coordinator(FakePort(answer=_replies([codec.encode(_delta(snapshot=True))])))
    coord._await_maps({"u1": (3, 0)})
    assert coord.fusion.fused_through("u1", 3) == 0
    assert coord.fusion.cells.flat[5] == 100


def test_snapshot_query_is_answered_with_the_map_as_broadcast() -> None:
    """Before the first broadcast a snapshot query gets no reply; after it, the broadcast map
    at the broadcast's seq, even if more was fused since."""
    port = FakePort()
    coord = _coordinator(port)
    coord._declare()
    early = port.ask("tandem/f/coord/map/snapshot")
    coord.loop.drain()
    assert early.closed and early.replies == []
    port.deliver("tandem/f/agent/u1/map", codec.encode(_delta(snapshot=False)))
    coord.loop.drain()
    coord._broadcast_map()
    late_cell = MapDelta(
        agent_id="u1",
        epoch=3,
        seq=1,
        layer="floor",
        geometry=GEOMETRY,
        indices=np.array([9], dtype=np.uint32),
        values=np.array([100], dtype=np.int8),
    )
    port.deliver("tandem/f/agent/u1/map", codec.encode(late_cell))
    asked = port.ask("tandem/f/coord/map/snapshot")
    coord.loop.drain()
    snap = codec.decode(asked.replies[0], MapDelta)
    assert snap.snapshot and snap.seq == 0 and snap.indices.tolist() == [2, 5]


def test_a_message_on_another_agents_key_is_rejected() -> None:
    """A status claiming to be from u2 on u1's key is rejected and creates no record."""
    port = FakePort()
    coord = _coordinator(port)
    coord._declare()
    status = AgentStatus(agent_id="u2", kind="ugv", state="ready", epoch=1, stamp_s=0, x_m=1, y_m=1)
    port.deliver("tandem/f/agent/u1/status", codec.encode(status))
    coord.loop.drain()
    assert coord.rejected == {"ProtocolError": 1} and "u2" not in coord.agents


def test_an_agent_that_drops_loses_its_goal_and_readiness() -> None:
    """When an agent's last token goes, it is no longer ready, its drop is counted and its
    goal is no longer assigned."""
    port = FakePort()
    coord = _coordinator(port)
    coord._declare()
    port.join(ALIVE_U1)
    status = AgentStatus(agent_id="u1", kind="ugv", state="ready", epoch=3, stamp_s=0, x_m=1, y_m=1)
    port.deliver("tandem/f/agent/u1/status", codec.encode(status))
    coord.loop.drain()
    assert [r.agent_id for r in coord._live()] == ["u1"]
    coord._assigned_goal["u1"] = (1.0, 1.0)
    port.leave(ALIVE_U1)
    coord.loop.drain()
    record = coord.agents["u1"]
    assert not record.ready and record.drops == 1 and coord._live() == []
    assert "u1" not in coord._assigned_goal
