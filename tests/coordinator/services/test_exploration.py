"""The coordinator service's owner loop against a fake bus port, without Zenoh."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np
import pytest

from coordinator.allocation import NearestAllocator
from coordinator.errors import CoordinatorError
from coordinator.services.exploration import (
    AgentRecord,
    CoordinatorConfig,
    ExplorationCoordinator,
)
from coordinator.services.orders import RESEND_AFTER_S
from gridmap.replica import MAX_HELD_DELTAS
from protocol import codec
from protocol.errors import BusError
from protocol.grid import GridGeometry
from protocol.messages import (
    AgentStatus,
    Assignment,
    CoordStatus,
    MapDelta,
    Message,
    Refusal,
    Report,
)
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
    coord.maps.await_maps({"u1": (3, 0)})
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
    coord.maps.await_maps({"u1": (3, 0)})
    assert coord.fusion.fused_through("u1", 3) == -1
    assert (coord.fusion.cells == -1).all()
    assert coord.rejected == {"ProtocolError": 2, "DecodeError": 1}


def test_resync_snapshot_fills_the_gap() -> None:
    """The agent's snapshot answering a resync is fused through its seq."""
    coord = _coordinator(FakePort(answer=_replies([codec.encode(_delta(snapshot=True))])))
    coord.maps.await_maps({"u1": (3, 0)})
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
    coord.orders.goal_of["u1"] = (1.0, 1.0)
    port.leave(ALIVE_U1)
    coord.loop.drain()
    record = coord.agents["u1"]
    assert not record.ready and record.drops == 1 and coord._live() == []
    assert "u1" not in coord.orders.goal_of


# -- the join handshake (issue 8, findings 7 and 8) -----------------------------------------

WORLD_A, WORLD_B = "aaaaaaaaaaaaaaaa", "bbbbbbbbbbbbbbbb"


def _handshake(port: FakePort, **config: object) -> ExplorationCoordinator:
    """A coordinator on WORLD_A with its streams declared and no agent known."""
    settings: dict[str, object] = {"fleet": "f", "map_wait_s": 0.05, "world_id": WORLD_A}
    coord = ExplorationCoordinator(
        port,
        CoordinatorConfig(**(settings | config)),  # type: ignore[arg-type]
        GEOMETRY,
        NearestAllocator(),
    )
    coord._declare()
    return coord


def _status(epoch: int, zid: str, **fields: object) -> bytes:
    base: dict[str, object] = {
        "agent_id": "u1",
        "kind": "ugv",
        "state": "ready",
        "epoch": epoch,
        "stamp_s": 0.0,
        "x_m": 1.0,
        "y_m": 1.0,
        "zid": zid,
        "world_id": WORLD_A,
    }
    return codec.encode(AgentStatus(**(base | fields)))  # type: ignore[arg-type]


def _refusals(port: FakePort) -> list[Refusal]:
    """Every refusal the coordinator put on its status stream."""
    messages: list[Message] = [codec.decode(p) for k, p in port.puts if k.endswith("coord/status")]
    return [m for m in messages if isinstance(m, Refusal)]


def test_an_agent_on_another_world_is_refused_told_and_never_fused() -> None:
    """A status with another world fingerprint is refused (naming both and the agent), the
    refusal goes out on the coordinator's status stream, and that process's map stays out."""
    port = FakePort()
    coord = _handshake(port)
    port.join("tandem/f/alive/agent/u1/za")
    port.deliver("tandem/f/agent/u1/map", codec.encode(_delta(snapshot=False)))  # epoch 3
    port.deliver("tandem/f/agent/u1/status", _status(3, "za", world_id=WORLD_B))
    coord.loop.drain()
    (refusal,) = _refusals(port)
    assert refusal.reason == "world" and refusal.epoch == 3 and refusal.zid == "za"
    assert WORLD_A in refusal.detail and WORLD_B in refusal.detail and "u1" in refusal.detail
    assert coord._live() == [] and (coord.fusion.cells == -1).all()
    port.deliver("tandem/f/agent/u1/status", _status(3, "za", world_id=WORLD_B))
    coord.loop.drain()
    assert len(_refusals(port)) == 2  # told again while it is still there


def test_a_run_whose_every_agent_is_refused_fails_at_once() -> None:
    """When every expected agent was refused the join ends with a CoordinatorError that
    says why, long before the join timeout."""
    port = FakePort()
    coord = _handshake(port, join_timeout_s=30.0)
    port.join("tandem/f/alive/agent/u1/za")
    port.deliver("tandem/f/agent/u1/status", _status(3, "za", world_id=WORLD_B))
    started = time.monotonic()
    with pytest.raises(CoordinatorError, match=f"only 0 of 1 agents joined; refused: .*{WORLD_B}"):
        coord._wait_for_fleet(lambda: False)
    assert time.monotonic() - started < 5.0


def test_an_unchecked_world_is_admitted() -> None:
    """An empty world_id on either side is not checked (old agents, tests)."""
    port = FakePort()
    coord = _handshake(port)
    port.join("tandem/f/alive/agent/u1/za")
    port.deliver("tandem/f/agent/u1/status", _status(3, "za", world_id=""))
    coord.loop.drain()
    assert [r.agent_id for r in coord._live()] == ["u1"] and _refusals(port) == []


def test_a_second_live_process_with_an_id_is_refused_and_a_restart_is_admitted() -> None:
    """Two live sessions with one id: the second is refused as a duplicate; once the first
    session's token is gone, a new process with the id is a rejoin."""
    port = FakePort()
    coord = _handshake(port)
    port.join("tandem/f/alive/agent/u1/za")
    port.deliver("tandem/f/agent/u1/status", _status(3, "za"))
    port.join("tandem/f/alive/agent/u1/zb")
    port.deliver("tandem/f/agent/u1/status", _status(4, "zb"))
    port.deliver(
        "tandem/f/agent/u1/map", codec.encode(dataclasses.replace(_delta(snapshot=True), epoch=4))
    )
    coord.loop.drain()
    (refusal,) = _refusals(port)
    assert refusal.reason == "duplicate-id" and (refusal.epoch, refusal.zid) == (4, "zb")
    assert "taken by another live process (epoch 3, session za)" in refusal.detail
    assert coord.agents["u1"].epoch == 3 and (coord.fusion.cells == -1).all()
    port.leave("tandem/f/alive/agent/u1/za")
    port.leave("tandem/f/alive/agent/u1/zb")
    port.join("tandem/f/alive/agent/u1/zc")
    port.deliver("tandem/f/agent/u1/status", _status(5, "zc"))
    coord.loop.drain()
    assert coord.agents["u1"].epoch == 5 and [r.agent_id for r in coord._live()] == ["u1"]


def test_a_status_before_the_token_is_not_acted_on() -> None:
    """Until its token is seen, an agent's subscriptions may not be known: no admission
    and no refusal yet (it repeats its status)."""
    port = FakePort()
    coord = _handshake(port)
    port.deliver("tandem/f/agent/u1/status", _status(3, "za", world_id=WORLD_B))
    coord.loop.drain()
    assert _refusals(port) == [] and coord._live() == []


def test_deltas_of_a_process_not_admitted_yet_are_fused_on_admission() -> None:
    """A delta that comes before its sender's status is parked, then fused when the status
    admits the process."""
    port = FakePort()
    coord = _handshake(port)
    port.join("tandem/f/alive/agent/u1/za")
    port.deliver("tandem/f/agent/u1/map", codec.encode(_delta(snapshot=False)))
    coord.loop.drain()
    assert coord.fusion.fused_through("u1", 3) == -1
    port.deliver("tandem/f/agent/u1/status", _status(3, "za"))
    coord.loop.drain()
    assert coord.fusion.fused_through("u1", 3) == 0 and coord.fusion.cells.flat[5] == 100


# -- recovery (issue 8, findings 17-20) -------------------------------------------------------


def test_a_restarted_coordinator_continues_after_the_agents_last_iteration() -> None:
    """Agents that executed up to iteration 7 under an earlier coordinator: the join asks
    for their maps at once and the run continues at iteration 8."""
    snapshot = dataclasses.replace(_delta(snapshot=True), seq=12)
    port = FakePort(answer=_replies([codec.encode(snapshot)]))
    coord = _handshake(port)
    port.join("tandem/f/alive/agent/u1/za")
    port.deliver("tandem/f/agent/u1/status", _status(3, "za", last_iteration=7, last_map_seq=12))
    coord._wait_for_fleet(lambda: False)
    assert port.queries == ["tandem/f/agent/u1/map/resync"]
    assert coord._iteration == 8 and coord.fusion.fused_through("u1", 3) == 12


def test_an_order_whose_report_is_missing_is_sent_again_to_a_ready_agent() -> None:
    """An agent that says "ready" without a report of this iteration's order gets it again
    (once per RESEND_AFTER_S): the order was lost, or the report was (an agent that executed
    it answers with its report again)."""
    now = [0.0]
    port = FakePort()
    coord = ExplorationCoordinator(
        port, CoordinatorConfig(fleet="f"), GEOMETRY, NearestAllocator(), clock=lambda: now[0]
    )
    coord._declare()
    port.join("tandem/f/alive/agent/u1/za")
    port.deliver("tandem/f/agent/u1/status", _status(3, "za"))
    coord.loop.drain()
    order = Assignment(iteration=0, agent_id="u1", has_goal=False, issuer="coord", epoch=0)
    coord.orders.sent = {"u1": (order, 0.0)}
    now[0] = RESEND_AFTER_S / 2
    port.deliver("tandem/f/agent/u1/status", _status(3, "za"))
    coord.loop.drain()
    assert port.sent("/assign", Assignment) == []
    now[0] = RESEND_AFTER_S * 1.5
    port.deliver("tandem/f/agent/u1/status", _status(3, "za"))
    port.deliver("tandem/f/agent/u1/status", _status(3, "za"))
    coord.loop.drain()
    assert port.sent("/assign", Assignment) == [order]
    now[0] = RESEND_AFTER_S * 5
    port.deliver("tandem/f/agent/u1/status", _status(3, "za", last_iteration=0))
    coord.loop.drain()
    assert port.sent("/assign", Assignment) == [order, order]


def test_the_status_query_answers_the_run_state() -> None:
    """A query on the status key is answered with the run state and the coordinator's epoch
    (an agent that missed a "done" reads it so)."""
    port = FakePort()
    coord = _handshake(port, epoch=42)
    coord._publish_status("done")
    asked = port.ask("tandem/f/coord/status")
    coord.loop.drain()
    status = codec.decode(asked.replies[0], CoordStatus)
    assert status.state == "done" and status.epoch == 42 and asked.closed


def test_with_no_live_agent_the_run_waits_for_one_to_come_back() -> None:
    """No live agent: the coordinator waits (up to partition_timeout_s) and goes on with
    whoever came back; nobody back within it is the end."""
    port = FakePort()
    coord = _handshake(port, partition_timeout_s=0.2)
    assert coord._await_return(lambda: False) == []
    port.join("tandem/f/alive/agent/u1/za")
    port.deliver("tandem/f/agent/u1/status", _status(3, "za"))
    assert [r.agent_id for r in coord._await_return(lambda: False)] == ["u1"]


def test_with_nothing_reachable_the_run_waits_for_agents_that_are_away() -> None:
    """An admitted agent is away (cut off, hung) when nothing reachable is left: the run
    waits up to partition_timeout_s for it (its map may hold what the fused map lacks), and
    plans again if it comes back; with nobody away it does not wait."""
    port = FakePort()
    coord = _handshake(port, partition_timeout_s=0.2)
    assert not coord.waits.await_absent(lambda: False)
    port.join("tandem/f/alive/agent/u1/za")
    port.deliver("tandem/f/agent/u1/status", _status(3, "za"))
    coord.loop.drain()
    assert coord.waits.absent() == []
    port.leave("tandem/f/alive/agent/u1/za")
    coord.loop.drain()
    assert coord.waits.absent() == ["u1"]
    started = time.monotonic()
    assert not coord.waits.await_absent(lambda: False)
    assert time.monotonic() - started >= 0.2
    port.join("tandem/f/alive/agent/u1/za")
    port.deliver("tandem/f/agent/u1/status", _status(3, "za"))
    assert coord.waits.await_absent(lambda: False)


def test_a_flood_past_a_gap_is_bounded_and_asks_for_a_resync() -> None:
    """Deltas past a gap beyond the held cap are dropped and the sender's map is resynced
    at the next iteration instead of being held."""
    snapshot = dataclasses.replace(_delta(snapshot=True), seq=MAX_HELD_DELTAS + 5)
    port = FakePort(answer=_replies([codec.encode(snapshot)]))
    coord = _handshake(port)
    port.join("tandem/f/alive/agent/u1/za")
    port.deliver("tandem/f/agent/u1/status", _status(3, "za"))
    for seq in range(1, MAX_HELD_DELTAS + 6):  # seq 0 is lost
        port.deliver(
            "tandem/f/agent/u1/map",
            codec.encode(dataclasses.replace(_delta(snapshot=False), seq=seq)),
        )
    coord.loop.drain()
    assert coord.fusion.held("u1")[0] < MAX_HELD_DELTAS
    assert "u1" in coord.admission.resync_due
    coord.maps.catch_up(coord._live())
    assert port.queries == ["tandem/f/agent/u1/map/resync"]
    assert coord.fusion.fused_through("u1", 3) == MAX_HELD_DELTAS + 5
    assert coord.fusion.held("u1") == (0, 0) and not coord.admission.resync_due


def _report(iteration: int, total_m: float, stamp_s: float) -> bytes:
    return codec.encode(
        Report(
            iteration=iteration,
            agent_id="u1",
            epoch=3,
            outcome="horizon",
            distance_m=1.0,
            total_distance_m=total_m,
            last_map_seq=0,
            x_m=1.0,
            y_m=1.0,
            stamp_s=stamp_s,
            path_xy=np.zeros((2, 2), dtype=np.float32),
        )
    )


def test_a_late_report_counts_its_driving_but_not_for_its_iteration() -> None:
    """A report after its iteration ended adds distance (the agent's odometry) and path,
    not a report of the current iteration; a copy counts nothing."""
    port = FakePort()
    coord = _handshake(port)
    port.join("tandem/f/alive/agent/u1/za")
    port.deliver("tandem/f/agent/u1/status", _status(3, "za", stamp_s=2.0))
    coord._iteration = 4
    port.deliver("tandem/f/agent/u1/report", _report(2, 7.5, 9.0))
    port.deliver("tandem/f/agent/u1/report", _report(4, 8.5, 10.0))
    port.deliver("tandem/f/agent/u1/report", _report(4, 8.5, 10.0))
    coord.loop.drain()
    record = coord.agents["u1"]
    assert record.distance_m == 8.5 and len(record.path) == 2
    assert list(coord.orders.reports) == ["u1"] and coord.orders.drive_s == 1.0  # 10 s - 9 s
