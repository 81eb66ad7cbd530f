"""The owner-loop skeleton: dispatch, deadlines on an injected clock, rejections, presence."""

from __future__ import annotations

import pytest

from protocol.errors import DecodeError, FieldError, ProtocolError
from protocol.loop import OwnerLoop, Presence
from tests.protocol.fake_port import FakePort


class FakeClock:
    """A clock that moves ``step_s`` every time it is read."""

    def __init__(self, step_s: float) -> None:
        self.now = 0.0
        self.step_s = step_s

    def __call__(self) -> float:
        self.now += self.step_s
        return self.now


def _loop(port: FakePort, clock: FakeClock | None = None) -> OwnerLoop:
    return OwnerLoop(port, name="test", clock=clock or FakeClock(0.0), poll_s=0.001)


def test_samples_reach_their_handler() -> None:
    """A sample on a subscribed key calls that subscription's handler with key and payload."""
    port, got = FakePort(), []
    loop = _loop(port)
    loop.subscribe("tandem/f/agent/*/map", lambda k, p: got.append((k, p)))
    loop.subscribe("tandem/f/coord/status", lambda k, p: got.append(("status", p)))
    port.deliver("tandem/f/agent/u1/map", b"m")
    port.deliver("tandem/f/coord/status", b"s")
    assert loop.drain() == 2
    assert got == [("tandem/f/agent/u1/map", b"m"), ("status", b"s")]


def test_pump_gives_up_at_the_deadline_of_the_injected_clock() -> None:
    """A condition that never holds ends the pump once the clock passes the timeout."""
    clock = FakeClock(0.25)
    loop = _loop(FakePort(), clock)
    assert loop.pump(lambda: False, timeout_s=1.0) is False
    assert 1.0 <= clock.now <= 1.75


def test_pump_stops_when_the_condition_holds_and_drains_the_rest() -> None:
    """Once the condition holds, what is already queued is handled before pump returns."""
    port, got = FakePort(), []
    loop = _loop(port, FakeClock(0.001))
    loop.subscribe("k/*", lambda k, p: got.append(p))
    for i in range(3):
        port.deliver(f"k/{i}", bytes([i]))
    assert loop.pump(lambda: len(got) >= 1, timeout_s=10.0) is True
    assert got == [b"\x00", b"\x01", b"\x02"]


def test_rejections_are_counted_by_error_class() -> None:
    """A handler's ProtocolError is counted under its class name and the loop goes on."""
    port = FakePort()
    loop = _loop(port)
    errors = iter([DecodeError("bad"), FieldError("nan"), DecodeError("worse"), None])

    def handler(key: str, payload: bytes) -> None:
        exc = next(errors)
        if exc is not None:
            raise exc

    loop.subscribe("k", handler)
    for _ in range(4):
        port.deliver("k", b"")
    assert loop.drain() == 4
    assert loop.rejected == {"DecodeError": 2, "FieldError": 1}


def test_rejections_are_logged_once_per_kind(caplog: pytest.LogCaptureFixture) -> None:
    """Only the first rejection of each error class is logged."""
    loop = _loop(FakePort())
    for _ in range(3):
        loop.reject(DecodeError("bad"), "k")
    loop.reject(FieldError("nan"), "k")
    assert [r.message.count("rejected") for r in caplog.records] == [1, 1]


def test_errors_not_listed_as_rejectable_propagate() -> None:
    """A handler failing with an error the loop was not told to reject is not swallowed."""
    port = FakePort()
    loop = OwnerLoop(port, name="test", rejects=(FieldError,))

    def handler(key: str, payload: bytes) -> None:
        raise DecodeError("not a FieldError")

    loop.subscribe("k", handler)
    port.deliver("k", b"")
    with pytest.raises(DecodeError):
        loop.drain()


def test_presence_join_and_drop_call_back_once_per_transition() -> None:
    """An id joins with its first token and drops with its last; extra tokens are silent."""
    port, events = FakePort(), []
    loop = _loop(port)
    loop.watch(
        "tandem/f/alive/agent/*/*",
        on_join=lambda i: events.append(("join", i)),
        on_drop=lambda i: events.append(("drop", i)),
    )
    port.join("tandem/f/alive/agent/u1/za")
    port.join("tandem/f/alive/agent/u1/zb")
    port.leave("tandem/f/alive/agent/u1/za")
    loop.drain()
    assert events == [("join", "u1")] and loop.presence.alive("u1")
    port.leave("tandem/f/alive/agent/u1/zb")
    port.leave("tandem/f/alive/agent/u1/zb")
    loop.drain()
    assert events == [("join", "u1"), ("drop", "u1")]
    assert not loop.presence.alive("u1") and not loop.presence.anyone()


def test_a_foreign_liveliness_key_is_rejected() -> None:
    """A token key outside the layout is counted as a KeyExprError, not a join."""
    port = FakePort()
    loop = _loop(port)
    loop.watch("tandem/f/alive/**")
    port.join("tandem/f/alive/agent/u1")
    loop.drain()
    assert loop.rejected == {"KeyExprError": 1} and not loop.presence.anyone()


def test_presence_names_the_sessions_that_hold_an_id() -> None:
    """Every session holding a token of an id is known, so a second process is seen."""
    presence = Presence()
    presence.join("u1", "a")
    presence.join("u1", "b")
    presence.leave("u1", "a")
    assert presence.sessions("u1") == frozenset({"b"}) and presence.sessions("u2") == frozenset()


def test_presence_ignores_a_drop_it_never_saw_join() -> None:
    """Leaving with a session that held no token is not a drop."""
    presence = Presence()
    assert presence.join("u1", "a") is True
    assert presence.leave("u1", "b") is False and presence.alive("u1")
    assert presence.leave("u2", "a") is False


def test_queries_are_answered_and_always_closed() -> None:
    """A query handler's payload is the reply; None closes without one; a failed reply is
    survived; every query is closed."""
    port = FakePort()
    loop = _loop(port)
    answers = iter([b"snap", None, b"late"])
    loop.serve("tandem/f/agent/u1/map/resync", lambda q: next(answers))
    asked = [
        port.ask("tandem/f/agent/u1/map/resync"),
        port.ask("tandem/f/agent/u1/map/resync"),
        port.ask("tandem/f/agent/u1/map/resync", fail=True),
    ]
    loop.drain()
    assert [q.replies for q in asked] == [[b"snap"], [], []]
    assert all(q.closed for q in asked) and not loop.rejected


def test_wiring_a_key_twice_is_refused() -> None:
    """Two handlers for one key expression of one kind would shadow each other."""
    loop = _loop(FakePort())
    loop.subscribe("k", lambda k, p: None)
    with pytest.raises(ProtocolError, match="already wired"):
        loop.subscribe("k", lambda k, p: None)


def test_send_off_announces_until_everyone_left() -> None:
    """The announcement repeats until the last watched id drops, then send_off returns."""
    port, said = FakePort(), []
    loop = _loop(port, FakeClock(0.01))
    loop.watch("tandem/f/alive/agent/*/*")
    port.join("tandem/f/alive/agent/u1/z")
    loop.drain()

    def announce() -> None:
        said.append("done")
        if len(said) == 2:
            port.leave("tandem/f/alive/agent/u1/z")

    assert loop.send_off(announce, timeout_s=100.0, period_s=0.05) is True
    assert said == ["done", "done"]


def test_send_off_gives_up_at_its_deadline() -> None:
    """Someone who never leaves stops the announcements once the timeout has passed."""
    port = FakePort()
    clock = FakeClock(0.01)
    loop = _loop(port, clock)
    loop.watch("tandem/f/alive/agent/*/*")
    port.join("tandem/f/alive/agent/u1/z")
    loop.drain()
    assert loop.send_off(lambda: None, timeout_s=1.0, period_s=0.1) is False
    assert clock.now > 1.0
