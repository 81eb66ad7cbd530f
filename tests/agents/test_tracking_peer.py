"""A tracking peer's flooding rounds over real loopback sessions, and its config."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator, Mapping

import pytest

from agents.errors import AgentConfigError
from agents.tracking_peer import TRACK_QOS, PeerConfig, StepInput, StepResult, TrackingPeer
from agents.tracking_worker import PeerWorker
from protocol.bus import Bus, Envelope, Inbox
from protocol.bus_config import BusConfig
from protocol.polling import wait_until

Graph = dict[str, tuple[str, ...]]


class RecordIds:
    """A decider that returns the ids of the records it was given."""

    def decide(self, own_id: str, records: Mapping[str, bytes]) -> tuple[str, ...]:
        """The record ids, checking each record is the robot's own bytes."""
        assert all(rec == _record(rid) for rid, rec in records.items())
        return tuple(records)


def _record(rid: str) -> bytes:
    return f"record of {rid}".encode() * (1 + len(rid))


def _ball(graph: Graph, root: str, radius: int) -> tuple[str, ...]:
    seen, frontier = {root}, [root]
    for _ in range(radius):
        frontier = [n for r in frontier for n in graph[r] if n not in seen]
        seen.update(frontier)
    return tuple(sorted(seen))


def _graph(edges: list[tuple[str, str]], nodes: list[str]) -> Graph:
    out: dict[str, set[str]] = {n: set() for n in nodes}
    for a, b in edges:
        out[a].add(b)
        out[b].add(a)
    return {n: tuple(sorted(v)) for n, v in out.items()}


class BusWorker(PeerWorker[tuple[str, ...]]):
    """A worker that keeps its peer's session, to wait for its publisher to match."""

    def __init__(self, bus: Bus, config: PeerConfig) -> None:
        super().__init__(TrackingPeer(bus, config, RecordIds()))
        self.bus = bus

    def matched(self, timeout_s: float) -> bool:
        """Wait until the peer's round publisher has a remote subscriber."""
        return self.bus.wait_matched([self.bus.publisher(self.peer.key, TRACK_QOS)], timeout_s)


@contextlib.contextmanager
def _workers(
    endpoint: str, ids: list[str], rounds: int, **kw: object
) -> Iterator[dict[str, BusWorker]]:
    with contextlib.ExitStack() as stack:
        stack.enter_context(Bus(BusConfig(mode="router", listen=(endpoint,))))
        workers: dict[str, BusWorker] = {}
        for rid in ids:
            bus = stack.enter_context(Bus(BusConfig(mode="client", connect=(endpoint,))))
            cfg = PeerConfig(fleet="t", agent_id=rid, rounds=rounds, **kw)  # type: ignore[arg-type]  # test forwards options
            workers[rid] = BusWorker(bus, cfg)
        for w in workers.values():
            w.start()
        try:
            yield workers
        finally:
            for w in workers.values():
                w.stop(10)


def _run(
    workers: Mapping[str, BusWorker], graph: Graph, step: int = 0
) -> dict[str, StepResult[tuple[str, ...]]]:
    for rid, w in workers.items():
        w.peer.listen_to(graph[rid])
    for rid, w in workers.items():
        if graph[rid]:
            assert w.matched(10)
    for rid, w in workers.items():
        w.submit(StepInput(step=step, record=_record(rid), neighbours=graph[rid]))
    return {rid: w.result(30) for rid, w in workers.items()}


class _Lossy(Inbox):
    """Forwards envelopes to ``target`` except the first ``bus.drops`` of the bus."""

    def __init__(self, target: Inbox, bus: LossyBus) -> None:
        super().__init__()
        self.target, self.bus = target, bus

    def push(self, envelope: Envelope) -> None:
        """Drop while the bus still owes drops, else forward."""
        with self.bus.lock:
            if self.bus.drops > 0:
                self.bus.drops -= 1
                self.bus.dropped.append(envelope.key)
                return
        self.target.push(envelope)


class LossyBus(Bus):
    """A bus whose subscriptions lose the first ``drops`` samples received."""

    def __init__(self, config: BusConfig, drops: int) -> None:
        super().__init__(config)
        self.lock = threading.Lock()
        self.drops = drops
        self.dropped: list[str] = []

    def subscribe(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        """Subscribe through a lossy inbox."""
        super().subscribe(key_expr, _Lossy(inbox, self), tag)


NODES = [f"r{i}" for i in range(7)]
EDGES = [("r0", "r1"), ("r1", "r2"), ("r2", "r3"), ("r3", "r4"), ("r1", "r5"), ("r5", "r6")]


def test_after_k_rounds_each_peer_holds_its_k_hop_ball(endpoint: str) -> None:
    """Flooding over the bus gives every peer exactly the records within `rounds` hops."""
    graph = _graph(EDGES, NODES)
    with _workers(endpoint, NODES, rounds=2) as workers:
        results = _run(workers, graph)
    for rid, res in results.items():
        assert res.complete
        assert res.decision == res.records == _ball(graph, rid, 2)
        assert res.stats.rounds == 2
        assert res.stats.messages_sent == 2


def test_new_only_flooding_gives_same_views_with_fewer_bytes(endpoint: str) -> None:
    """Sending only newly learned records yields the same views and fewer bytes."""
    graph = _graph(EDGES, NODES)
    with _workers(endpoint, NODES, rounds=3) as workers:
        full = _run(workers, graph, step=0)
    with _workers(endpoint, NODES, rounds=3, flood="new") as workers:
        new = _run(workers, graph, step=0)
    assert {r: v.records for r, v in full.items()} == {r: v.records for r, v in new.items()}
    assert sum(v.stats.bytes_sent for v in new.values()) < sum(
        v.stats.bytes_sent for v in full.values()
    )


def test_consecutive_steps_with_changing_neighbours(endpoint: str) -> None:
    """Steps run back to back and each uses that step's communication graph."""
    first = _graph(EDGES, NODES)
    second = _graph([("r0", "r6"), ("r6", "r3"), ("r2", "r4")], NODES)
    with _workers(endpoint, NODES, rounds=2) as workers:
        a = _run(workers, first, step=0)
        b = _run(workers, second, step=1)
    assert all(a[r].records == _ball(first, r, 2) for r in NODES)
    assert all(b[r].records == _ball(second, r, 2) for r in NODES)


def test_late_subscriber_recovers_by_stalled_resend(endpoint: str) -> None:
    """A neighbour that subscribes after the other's first put still completes the rounds."""
    with _workers(endpoint, ["a", "b"], rounds=2, resend_after_s=0.02) as workers:
        workers["a"].peer.listen_to(("b",))
        workers["a"].submit(StepInput(step=0, record=_record("a"), neighbours=("b",)))
        # "b" subscribes only when its step starts, after "a" published round 0.
        assert wait_until(lambda: workers["a"].peer.totals().messages_sent > 0, 10)
        workers["b"].submit(StepInput(step=0, record=_record("b"), neighbours=("a",)))
        res = {r: workers[r].result(30) for r in ("a", "b")}
    assert all(v.complete and v.records == ("a", "b") for v in res.values())
    assert res["a"].stats.messages_resent + res["b"].stats.messages_resent > 0


def test_absent_neighbour_ends_the_step_incomplete(endpoint: str) -> None:
    """A neighbour that never sends makes the round time out with no decision."""
    with _workers(endpoint, ["a"], rounds=2, round_timeout_s=0.3, resend_after_s=0.1) as workers:
        workers["a"].submit(StepInput(step=0, record=_record("a"), neighbours=("ghost",)))
        res = workers["a"].result(10)
    assert res.decision is None
    assert res.missing == ("ghost",)
    assert res.stats.rounds == 0


def test_isolated_peer_decides_on_its_own_record(endpoint: str) -> None:
    """A robot with no neighbours finishes every round at once with its own record."""
    with _workers(endpoint, ["solo"], rounds=4) as workers:
        workers["solo"].submit(StepInput(step=3, record=_record("solo"), neighbours=()))
        res = workers["solo"].result(10)
    assert res.decision == ("solo",) and res.stats.rounds == 4
    assert res.stats.messages_sent == res.stats.messages_resent == 0


def test_peer_that_loses_its_first_received_message_still_completes(endpoint: str) -> None:
    """A round lost after matching is recovered by the stalled re-send, views unchanged."""
    ids = ["a", "b", "c"]
    graph = _graph([("a", "b"), ("b", "c")], ids)
    with contextlib.ExitStack() as stack:
        stack.enter_context(Bus(BusConfig(mode="router", listen=(endpoint,))))
        workers: dict[str, BusWorker] = {}
        lossy = LossyBus(BusConfig(mode="client", connect=(endpoint,)), drops=1)
        stack.enter_context(lossy)
        for rid in ids:
            bus = lossy if rid == "b" else Bus(BusConfig(mode="client", connect=(endpoint,)))
            if rid != "b":
                stack.enter_context(bus)
            cfg = PeerConfig(fleet="t", agent_id=rid, rounds=3, resend_after_s=0.02)
            workers[rid] = BusWorker(bus, cfg)
            workers[rid].start()
            stack.callback(workers[rid].stop, 10)
        results = _run(workers, graph)
    assert len(lossy.dropped) == 1
    assert all(r.complete and r.records == _ball(graph, i, 3) for i, r in results.items())
    assert sum(r.stats.messages_resent for r in results.values()) > 0


def test_stall_resends_back_off(endpoint: str) -> None:
    """Re-sends to a silent neighbour double their interval instead of repeating."""
    opts = {"round_timeout_s": 0.7, "resend_after_s": 0.1, "resend_max_s": 1.0}
    with _workers(endpoint, ["a"], rounds=1, **opts) as workers:
        workers["a"].submit(StepInput(step=0, record=_record("a"), neighbours=("ghost",)))
        res = workers["a"].result(10)
    # A fixed 0.1 s timer would re-send about 6 times; 0.1, 0.3 and 0.7 s allow at most 3.
    assert res.missing == ("ghost",)
    assert 1 <= res.stats.messages_resent <= 3


def test_peer_config_rejects_bad_values() -> None:
    """Negative rounds and a resend interval longer than the deadline are refused."""
    with pytest.raises(AgentConfigError, match="rounds"):
        PeerConfig(fleet="t", agent_id="a", rounds=-1)
    with pytest.raises(AgentConfigError, match="resend_after_s"):
        PeerConfig(fleet="t", agent_id="a", rounds=1, round_timeout_s=1, resend_after_s=2)
    with pytest.raises(AgentConfigError, match="resend_max_s"):
        PeerConfig(fleet="t", agent_id="a", rounds=1, resend_after_s=0.5, resend_max_s=0.1)
    with pytest.raises(AgentConfigError, match="resend_round_factor"):
        PeerConfig(fleet="t", agent_id="a", rounds=1, resend_round_factor=float("nan"))
