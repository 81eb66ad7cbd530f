"""The rounds of one tracking peer: its bookkeeping (RoundBook), the TrackRound message, and
the peer's rounds against the fake port in virtual time (timings exact, no sessions)."""

from __future__ import annotations

import heapq
from collections.abc import Mapping

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from agents.tracking_peer import TRACK_QOS, PeerConfig, StepInput, StepResult, TrackingPeer
from agents.tracking_round import RoundBook, SentRound
from protocol import codec
from protocol.errors import BusError, FieldError
from protocol.keys import agent_key
from protocol.messages import TrackRound
from protocol.port import Envelope, Inbox
from tests.protocol.fake_port import FakePort


def _book(**kw: float) -> RoundBook:
    opts = {"resend_after_s": 0.1, "resend_max_s": 1.0, "resend_round_factor": 2.0} | kw
    return RoundBook(rounds=2, **opts)


def test_round_book_keeps_each_round_once_and_none_from_the_past() -> None:
    """A duplicate, or a round for a position already passed, is not kept."""
    book = _book()
    book.move_to((1, 0))
    assert book.offer("b", TrackRound.pack("b", 1, 0, {}))
    assert not book.offer("b", TrackRound.pack("b", 1, 0, {}))
    assert not book.offer("c", TrackRound.pack("c", 0, 5, {}))
    assert book.missing((1, 0), ("b", "c")) == ("c",)
    assert book.take((1, 0), "b").agent_id == "b"
    assert book.missing((1, 0), ("b",)) == ("b",)


def test_round_book_drops_rounds_it_moves_past() -> None:
    """Moving on drops the held rounds of earlier positions and says how many."""
    book = _book()
    book.move_to((0, 0))
    for k in range(3):
        book.offer("b", TrackRound.pack("b", 0, k, {}))
    assert book.move_to((0, 2)) == 2
    assert book.missing((0, 2), ("b",)) == ()


def test_round_book_holds_the_two_latest_sent_rounds() -> None:
    """Only the last two sent rounds can be re-sent, plain or flagged stalled."""
    book = _book()
    for k in range(3):
        book.sent(SentRound(position=(0, k), plain=b"p%d" % k, stalled=b"s%d" % k))
    assert book.payload((0, 0), stalled=False) is None
    assert book.payload((0, 1), stalled=False) == b"p1"
    assert book.payload((0, 2), stalled=True) == b"s2"


def test_round_book_answers_a_stall_once_per_interval() -> None:
    """A position answered at t is due again only resend_after_s later."""
    book = _book()
    assert book.answer_due((0, 1), 5.0)
    book.answered((0, 1), 5.0)
    assert not book.answer_due((0, 1), 5.05)
    assert book.answer_due((0, 1), 5.25)


def test_round_book_stall_timer_follows_slow_rounds_and_is_capped() -> None:
    """The first wait is factor * the slowest recent round (within bounds); waits double."""
    book = _book()
    assert book.first_wait_s() == 0.1
    book.round_took(0.3)
    assert book.first_wait_s() == pytest.approx(0.6)
    book.round_took(2.0)
    assert book.first_wait_s() == 1.0
    assert book.next_wait_s(0.4) == 0.8 and book.next_wait_s(0.8) == 1.0


def test_round_book_remembers_only_the_last_rounds_durations() -> None:
    """A slow round older than the last ``rounds`` rounds no longer stretches the wait."""
    book = _book()
    book.round_took(0.4)
    book.round_took(0.01)
    book.round_took(0.01)
    assert book.first_wait_s() == 0.1


@given(
    records=st.dictionaries(
        st.from_regex(r"[A-Za-z0-9_\-]{1,8}", fullmatch=True), st.binary(max_size=40), max_size=8
    ),
    step=st.integers(0, 1000),
    stalled=st.booleans(),
)
def test_track_round_round_trip(records: dict[str, bytes], step: int, stalled: bool) -> None:
    """Any packed set of records survives the codec and unpacks to the same mapping."""
    msg = TrackRound.pack("peer-1", step, 2, records, stalled=stalled)
    back = codec.decode(codec.encode(msg), TrackRound)
    assert back == msg
    assert back.records() == records


def test_track_round_rejects_inconsistent_lengths() -> None:
    """Lengths that do not add up to the blob size are refused."""
    with pytest.raises(FieldError, match="add up"):
        TrackRound(
            agent_id="a",
            step=0,
            round_index=0,
            record_ids=("x",),
            lengths=np.array([5], dtype=np.uint32),
            blob=np.zeros(3, dtype=np.uint8),
        )


def test_track_round_rejects_repeated_ids() -> None:
    """One robot id twice in a round is refused."""
    with pytest.raises(FieldError, match="repeat"):
        TrackRound(
            agent_id="a",
            step=0,
            round_index=0,
            record_ids=("x", "x"),
            lengths=np.zeros(2, dtype=np.uint32),
        )


# --- one peer's rounds against the fake port, in virtual time --------------------------------


class RecordIds:
    """A decider that returns the ids of the records it was given."""

    def decide(self, own_id: str, records: Mapping[str, bytes]) -> tuple[str, ...]:
        """The record ids, checking each record is the robot's own bytes."""
        assert all(rec == _record(rid) for rid, rec in records.items())
        return tuple(records)


def _record(rid: str) -> bytes:
    return f"record of {rid}".encode() * (1 + len(rid))


class VirtualNet:
    """Virtual time for one peer on a :class:`FakePort`.

    The peer's waits advance the clock instead of sleeping (see :class:`VirtualInbox`);
    rounds of its neighbours are delivered at scheduled times, and ``answer`` plays a
    neighbour answering the peer's stalled re-sends.
    """

    def __init__(self, answer: dict[str, float] | None = None) -> None:
        self.now = 0.0
        self.answer = answer or {}
        self.port = FakePort(on_put=self._on_put)
        self.puts: list[tuple[float, TrackRound]] = []
        self.held: dict[tuple[str, int, int], TrackRound] = {}
        self._due: list[tuple[float, int, str, bytes]] = []

    def clock(self) -> float:
        """The virtual time."""
        return self.now

    def send(self, at_s: float, msg: TrackRound, *, lost: bool = False) -> None:
        """A neighbour sends ``msg`` at ``at_s`` (lost: only kept to answer a stall)."""
        self.held[(msg.agent_id, msg.step, msg.round_index)] = msg
        if not lost:
            self.raw(at_s, agent_key("t", msg.agent_id, "track"), codec.encode(msg))

    def raw(self, at_s: float, key: str, payload: bytes) -> None:
        """Deliver ``payload`` on ``key`` at ``at_s``."""
        heapq.heappush(self._due, (at_s, len(self.puts) + len(self._due), key, payload))

    def advance(self, timeout_s: float) -> None:
        """Let ``timeout_s`` pass, or less if a delivery falls due meanwhile."""
        until = self.now + timeout_s
        if self._due and self._due[0][0] <= until:
            at_s, _, key, payload = heapq.heappop(self._due)
            self.now = max(self.now, at_s)
            self.port.deliver(key, payload)
        else:
            self.now = until

    def _on_put(self, key: str, payload: bytes) -> None:
        msg = codec.decode(payload, TrackRound)
        self.puts.append((self.now, msg))
        for ident, latency_s in self.answer.items():
            held = self.held.get((ident, msg.step, msg.round_index))
            if msg.stalled and held is not None:
                self.send(self.now + latency_s, held)


class VirtualInbox(Inbox):
    """An inbox whose waits advance a :class:`VirtualNet`'s clock."""

    def __init__(self, net: VirtualNet) -> None:
        super().__init__()
        self.net = net

    def get(self, timeout_s: float | None) -> Envelope | None:
        """The next envelope; when none is queued, let time pass (deliveries included)."""
        got = super().get(0)
        if got is None and timeout_s is not None and timeout_s > 0:
            self.net.advance(timeout_s)
            got = super().get(0)
        return got


def _peer(net: VirtualNet, **kw: object) -> TrackingPeer[tuple[str, ...]]:
    opts: dict[str, object] = {"round_timeout_s": 5.0, "resend_after_s": 0.1} | kw
    cfg = PeerConfig(fleet="t", agent_id="a", **opts)  # type: ignore[arg-type]  # test forwards options
    peer = TrackingPeer(net.port, cfg, RecordIds(), clock=net.clock)
    peer.loop.inbox = VirtualInbox(net)  # before any subscription, so every one uses it
    return peer


def _round(sender: str, k: int, ids: tuple[str, ...], step: int = 0) -> TrackRound:
    return TrackRound.pack(sender, step, k, {i: _record(i) for i in ids})


def _step(peer: TrackingPeer[tuple[str, ...]], *nbrs: str) -> StepResult[tuple[str, ...]]:
    return peer.run_step(StepInput(step=0, record=_record("a"), neighbours=nbrs))


def test_fake_peer_gathers_its_neighbours_records_round_by_round() -> None:
    """Two rounds on a path x-b-a-c: the peer holds a, b, c, x; one put per round."""
    net = VirtualNet()
    net.send(0.01, _round("b", 0, ("b",)))
    net.send(0.02, _round("c", 0, ("c",)))
    net.send(0.03, _round("b", 1, ("a", "b", "x")))
    net.send(0.04, _round("c", 1, ("a", "c")))
    res = _step(_peer(net, rounds=2), "b", "c")
    assert res.complete and res.decision == res.records == ("a", "b", "c", "x")
    assert [(m.round_index, m.stalled, tuple(m.record_ids)) for _, m in net.puts] == [
        (0, False, ("a",)),
        (1, False, ("a", "b", "c")),
    ]
    assert res.stats.rounds == 2 and res.stats.messages_received == 4
    assert res.stats.bytes_sent == sum(len(codec.encode(m)) for _, m in net.puts)


def test_fake_peer_floods_only_new_records_when_asked() -> None:
    """With flood="new" the second round carries only what the first round taught."""
    net = VirtualNet()
    net.send(0.01, _round("b", 0, ("b",)))
    net.send(0.02, _round("b", 1, ("a", "b", "x")))
    res = _step(_peer(net, rounds=2, flood="new"), "b")
    assert res.records == ("a", "b", "x")
    assert [tuple(m.record_ids) for _, m in net.puts] == [("a",), ("b",)]


def test_fake_stall_resends_double_their_wait_until_the_deadline() -> None:
    """A silent neighbour gets stalled re-sends at 0.1 and 0.3 s; the round ends at 0.7 s."""
    net = VirtualNet()
    res = _step(_peer(net, rounds=1, round_timeout_s=0.7, resend_max_s=1.0), "ghost")
    assert [m.stalled for _, m in net.puts] == [False, True, True]
    assert [t for t, _ in net.puts] == pytest.approx([0.0, 0.1, 0.3])
    assert net.now == pytest.approx(0.7)
    assert res.missing == ("ghost",) and res.decision is None and res.stats.rounds == 0
    assert res.stats.messages_sent == 1 and res.stats.messages_resent == 2


def test_fake_resend_wait_is_capped() -> None:
    """Doubling stops at resend_max_s: re-sends at 0.1, 0.3, 0.5, 0.7 s with a 0.2 s cap."""
    net = VirtualNet()
    _step(_peer(net, rounds=1, round_timeout_s=0.8, resend_max_s=0.2), "ghost")
    assert [t for t, _ in net.puts[1:]] == pytest.approx([0.1, 0.3, 0.5, 0.7])


def test_fake_progress_restarts_the_back_off() -> None:
    """A neighbour's round arriving resets the wait to its first value."""
    net = VirtualNet()
    net.send(0.25, _round("b", 0, ("b",)))
    _step(_peer(net, rounds=1, round_timeout_s=0.6), "b", "c")
    # 0.1 (then wait 0.2: due 0.3), b at 0.25 resets: 0.35, then 0.55.
    assert [t for t, _ in net.puts[1:]] == pytest.approx([0.1, 0.35, 0.55])


def test_fake_first_resend_waits_for_a_multiple_of_the_slowest_round() -> None:
    """After a 0.3 s round, a stall is re-sent only 2 x 0.3 s later."""
    net = VirtualNet()
    net.send(0.3, _round("b", 0, ("b",)))
    _step(_peer(net, rounds=2, round_timeout_s=1.0), "b")
    round_1 = [(t, m.stalled) for t, m in net.puts if m.round_index == 1][:2]
    assert [stalled for _, stalled in round_1] == [False, True]
    assert [t for t, _ in round_1] == pytest.approx([0.3, 0.9])


def test_fake_lost_round_is_recovered_by_the_neighbours_answer() -> None:
    """A neighbour's lost round comes back when it answers the stalled re-send."""
    net = VirtualNet(answer={"b": 0.01})
    net.send(0.0, _round("b", 0, ("b",)), lost=True)
    res = _step(_peer(net, rounds=1), "b")
    assert res.complete and res.records == ("a", "b")
    assert res.stats.messages_resent == 1 and net.now == pytest.approx(0.11)


def test_fake_idle_peer_answers_a_stalled_neighbour_once_per_interval() -> None:
    """Between steps a stalled round is answered with the plain round, at most every 0.1 s."""
    net = VirtualNet()
    net.send(0.01, _round("b", 0, ("b",)))
    peer = _peer(net, rounds=1)
    _step(peer, "b")
    stalled = codec.encode(TrackRound.pack("b", 0, 0, {}, stalled=True))
    key = agent_key("t", "b", "track")
    for at_s in (0.05, 0.06, 0.2):
        net.now = at_s
        net.port.deliver(key, stalled)
        peer.service()
    answers = [(t, m) for t, m in net.puts[1:]]
    assert [t for t, _ in answers] == pytest.approx([0.05, 0.2])
    assert all(not m.stalled and m.round_index == 0 for _, m in answers)
    assert peer.totals().messages_ignored == 3  # b's stalled copies are past rounds


def test_fake_bad_rounds_are_rejected_by_class_and_the_step_completes() -> None:
    """A malformed payload and a round of another robot are counted, logged, not fatal."""
    net = VirtualNet()
    key = agent_key("t", "b", "track")
    net.raw(0.01, key, b"\x00not msgpack")
    net.raw(0.02, key, codec.encode(_round("z", 0, ("z",))))
    net.send(0.03, _round("b", 0, ("b",)))
    peer = _peer(net, rounds=1)
    res = _step(peer, "b")
    assert res.complete and res.records == ("a", "b")
    assert sum(peer.loop.rejected.values()) == 2 and peer.loop.rejected["FieldError"] == 1
    assert res.stats.messages_received == 3 and res.stats.messages_ignored == 2


def test_fake_failed_answer_is_not_fatal() -> None:
    """An answer whose put fails (the session went) is logged; the neighbour asks again."""
    net = VirtualNet()
    net.send(0.01, _round("b", 0, ("b",)))
    peer = _peer(net, rounds=1)
    _step(peer, "b")

    def gone(key: str, payload: bytes) -> None:
        raise BusError("session closed")

    net.port.on_put = gone
    net.port.deliver(agent_key("t", "b", "track"), codec.encode(_round("b", 0, (), step=0)))
    net.port.deliver(
        agent_key("t", "b", "track"),
        codec.encode(TrackRound.pack("b", 0, 0, {}, stalled=True)),
    )
    peer.service()
    assert not peer.loop.rejected


def test_fake_isolated_peer_puts_nothing() -> None:
    """Without neighbours every round finishes at once and nothing is published."""
    net = VirtualNet()
    res = _step(_peer(net, rounds=3))
    assert res.decision == ("a",) and res.stats.rounds == 3
    assert net.port.puts == [] and net.port.subscriptions == []


def test_fake_peer_subscribes_once_per_neighbour() -> None:
    """Each neighbour's track key is subscribed to once, however many steps name it."""
    net = VirtualNet()
    peer = _peer(net, rounds=1)
    peer.listen_to(["b", "c", "a"])
    peer.listen_to(["c", "d"])
    assert [k for k, _, _ in net.port.subscriptions] == [
        agent_key("t", n, "track") for n in ("b", "c", "d")
    ]
    assert net.port.publishers == {agent_key("t", "a", "track"): TRACK_QOS}
