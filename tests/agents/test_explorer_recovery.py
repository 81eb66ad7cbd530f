"""The exploring agent's handshake and recovery: refusals, a lost coordinator, missed "done"."""

from __future__ import annotations

import time

import pytest

from agents.base import AgentConfig
from agents.errors import AgentRefusedError, CoordinatorLostError
from agents.explorer import ExplorerAgent
from gridmap.planning import GridPathPlanner
from protocol import codec
from protocol.messages import AgentStatus, Assignment, CoordStatus, Refusal, Report
from tests.agents.test_explorer import (
    _Blind,
    _Still,
    _wired,
)
from tests.protocol.fake_port import FakePort

# -- handshake and recovery (issue 8, findings 7, 8, 17-19) --------------------------------

COORD_STATUS = "tandem/f/coord/status"
COORD_TOKEN = "tandem/f/alive/coordinator/coord/zc"


def _refusal(epoch: int, zid: str = "") -> bytes:
    return codec.encode(
        Refusal(agent_id="u1", epoch=epoch, reason="duplicate-id", detail="id taken", zid=zid)
    )


def _agent_with(port: FakePort, **config: object) -> ExplorerAgent:
    settings: dict[str, object] = {"agent_id": "u1", "fleet": "f", "query_timeout_s": 0.05}
    return ExplorerAgent(
        port,
        AgentConfig(**(settings | config)),  # type: ignore[arg-type]
        vehicle=_Still(),
        sensor=_Blind(),
        planner=GridPathPlanner(0.0),
    )


def test_the_status_carries_the_handshake() -> None:
    """The status names the world, the session and the last iteration executed."""
    port = FakePort(zid="zz")
    agent = _agent_with(port, world_id="00ff")
    agent._execute(Assignment(iteration=6, agent_id="u1", has_goal=False, issuer="coord", epoch=0))
    agent.publish_status("ready")
    status = port.sent("/status", AgentStatus)[-1]
    assert (status.world_id, status.zid, status.last_iteration) == ("00ff", "zz", 6)


def test_a_refusal_of_this_process_ends_the_run_with_its_reason() -> None:
    """A refusal naming this process's epoch and session ends run() with AgentRefusedError
    carrying the coordinator's words; one for another process of the id is ignored."""
    port = FakePort(zid="zz")

    def on_put(key: str, payload: bytes) -> None:
        if key.endswith("/status"):
            port.deliver(COORD_STATUS, _refusal(2, "zother"))  # another process: ignored
            port.deliver(COORD_STATUS, _refusal(1, "zz"))

    port.on_put = on_put
    with pytest.raises(AgentRefusedError, match="refused this agent: id taken"):
        _agent_with(port, epoch=1).run()


def test_a_lost_coordinator_is_logged_once_the_order_dropped_and_left_after_the_deadline(
    caplog: pytest.LogCaptureFixture,
) -> None:
    """When the coordinator's token goes the agent drops the order it had not started,
    keeps announcing "ready", and leaves with CoordinatorLostError after its deadline."""
    port = FakePort()
    agent = _agent_with(port, coordinator_timeout_s=0.3)

    def on_token(key: str) -> None:
        port.join(COORD_TOKEN)
        order = Assignment(
            iteration=0, agent_id="u1", has_goal=False, issuer="coord", epoch=0, map_seq=5
        )  # map not in
        port.deliver("tandem/f/agent/u1/assign", codec.encode(order))

    def on_put(key: str, payload: bytes) -> None:
        if key.endswith("/status") and codec.decode(payload, AgentStatus).state == "moving":
            port.leave(COORD_TOKEN)

    port.on_token, port.on_put = on_token, on_put
    started = time.monotonic()
    with pytest.raises(CoordinatorLostError, match="no coordinator"):
        agent.run()
    assert 0.3 < time.monotonic() - started < 5.0
    assert agent._pending is None and port.sent("/report", Report) == []
    assert caplog.text.count("lost the coordinator") == 1
    assert port.sent("/status", AgentStatus)[-1].state == "ready"


def test_a_done_missed_is_read_by_query_when_a_coordinator_appears() -> None:
    """An agent that missed the "done" broadcast reads it by querying the coordinator's
    status when the coordinator's token appears (or again while idle)."""
    done = codec.encode(CoordStatus(iteration=3, state="done"))
    port = FakePort(answer=lambda selector: [done] if selector == COORD_STATUS else [])

    def on_token(key: str) -> None:
        port.join(COORD_TOKEN)

    port.on_token = on_token
    agent = _agent_with(port)
    agent.run()
    assert COORD_STATUS in port.queries and agent.done


def test_a_copy_of_an_order_is_executed_once() -> None:
    """An order sent again (the coordinator missed its report, lost in a dropout) is not
    driven twice: the agent sends the same report again."""
    port = FakePort()
    agent = _wired(port)
    order = codec.encode(
        Assignment(iteration=2, agent_id="u1", has_goal=False, issuer="coord", epoch=0)
    )
    port.deliver("tandem/f/agent/u1/assign", order)
    agent.loop.drain()
    agent._tick()
    port.deliver("tandem/f/agent/u1/assign", order)
    agent.loop.drain()
    agent._tick()
    reports = port.sent("/report", Report)
    assert [r.iteration for r in reports] == [2, 2] and reports[0] == reports[1]
    assert agent.stats.iterations == 1


def test_the_agent_announces_ready_again_after_its_work() -> None:
    """After an order the agent goes on saying "ready" (a coordinator that dropped it, or a
    new one, plans for it again), with the last iteration it executed."""
    port = FakePort()
    done = codec.encode(CoordStatus(iteration=0, state="done"))
    statuses: list[AgentStatus] = []

    def on_put(key: str, payload: bytes) -> None:
        if not key.endswith("/status"):
            return
        statuses.append(codec.decode(payload, AgentStatus))
        if len(statuses) == 1:
            order = Assignment(iteration=0, agent_id="u1", has_goal=False, issuer="coord", epoch=0)
            port.deliver("tandem/f/agent/u1/assign", codec.encode(order))
        elif statuses[-1].last_iteration == 0:
            port.deliver(COORD_STATUS, done)

    port.on_put = on_put
    _agent_with(port, status_period_s=0.01).run()
    assert [s.state for s in statuses][-2:] == ["ready", "done"]
    assert statuses[-2].last_iteration == 0
