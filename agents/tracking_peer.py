"""Peer-to-peer rounds of the local tracking algorithm (thesis ch. 3; Sung et al. 1706.02245).

Every tracking agent holds an opaque *record* (what it knows about itself: its motion
primitives and the targets they see). A planning step is ``rounds`` synchronous flooding
rounds over the bus: at round k the agent publishes every record it knows on its own key
``tandem/<fleet>/agent/<id>/track`` (a :class:`~protocol.messages.TrackRound`), waits until
it holds the round-k message of every communication-graph neighbour (it subscribes to those
keys only), and merges their records. After k rounds it holds exactly the records of the
robots within k hops; then an injected :class:`LocalDecider` turns them into its decision.
What a decision is, and how records are read, is the decider's business: this module never
looks inside a record.

The peer runs on the owner-loop skeleton (:class:`~protocol.loop.OwnerLoop`) over a
:class:`~protocol.port.BusPort`: subscriptions only enqueue, the loop's pump waits for each
round, and a malformed or foreign round is rejected by error class (``loop.rejected``),
counted as ignored and never fatal.

Delivery: a put made before Zenoh knows the remote subscriber is dropped, which happens when
a new neighbour appears (the owner should wait for the publisher of :attr:`TrackingPeer.key`
to match first; see ``Bus.wait_matched``). An agent stalled on round k re-sends its own
round k flagged ``stalled``; a receiver that has sent its round k answers with it
(unflagged, so answers never ask back). That recovers every loss: if a neighbour has not
sent round k yet, it is itself waiting on an earlier round and stalls in turn, down to a
round somebody has sent. Keeping the two latest rounds suffices, since an agent is at most
one round ahead of any neighbour (it cannot finish round k without their round k).
Duplicates are ignored.

The stall timer is adaptive, because most silences are not losses: agents sharing one
process (and its interpreter lock) are often merely slow. The first re-send comes after
``max(resend_after_s, resend_round_factor * longest of the last rounds)`` without progress;
each further one waits twice as long (up to ``resend_max_s``); a neighbour's round
arriving resets the back-off. An agent without neighbours publishes nothing.

The bookkeeping of rounds (held, sent, answered, the stall timer) is
:class:`~agents.tracking_round.RoundBook`; :class:`~agents.tracking_worker.PeerWorker` runs
a peer on its own thread.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Final, Generic, Literal, Protocol, TypeVar

from agents.errors import AgentConfigError
from agents.tracking_round import Position, RoundBook, SentRound
from protocol.codec import decode, encode
from protocol.errors import BusError, FieldError, KeyExprError
from protocol.keys import agent_key, check_chunk, parse_agent_key
from protocol.loop import Clock, OwnerLoop
from protocol.messages import TrackRound
from protocol.port import BusPort, PublisherPort, QosClass

__all__ = [
    "TRACK_QOS",
    "FloodMode",
    "LocalDecider",
    "PeerConfig",
    "PeerStats",
    "StepInput",
    "StepResult",
    "TrackingPeer",
]

log = logging.getLogger(__name__)

D = TypeVar("D")
D_co = TypeVar("D_co", covariant=True)
FloodMode = Literal["all", "new"]
#: The QoS class of the rounds (reliable control traffic).
TRACK_QOS: Final[QosClass] = "control"


class LocalDecider(Protocol[D_co]):
    """Turns the records an agent gathered into its decision (e.g. a motion primitive)."""

    def decide(self, own_id: str, records: Mapping[str, bytes]) -> D_co:
        """Decide for ``own_id`` from the records of every robot within the round radius."""
        ...


@dataclass(frozen=True, slots=True, kw_only=True)
class PeerConfig:
    """One tracking agent's parameters.

    Attributes:
        fleet: Fleet name (a key chunk).
        agent_id: This agent's id (a key chunk).
        rounds: Synchronous rounds per planning step (the hop radius of the view).
        round_timeout_s: Deadline for one round; past it the step ends incomplete.
        resend_after_s: Least wait without progress before a stalled agent re-sends; the
            wait grows with the last round's duration and doubles per unanswered re-send.
        resend_max_s: Longest wait between two re-sends of one stall.
        resend_round_factor: The first re-send of a stall waits at least this many times
            the longest of the last ``rounds`` rounds.
        flood: ``"all"`` sends every known record each round; ``"new"`` only those learned
            in the previous round (same views, fewer bytes).
    """

    fleet: str
    agent_id: str
    rounds: int
    round_timeout_s: float = 30.0
    resend_after_s: float = 0.05
    resend_max_s: float = 2.0
    resend_round_factor: float = 2.0
    flood: FloodMode = "all"

    def __post_init__(self) -> None:
        try:
            check_chunk(self.fleet, "fleet")
            check_chunk(self.agent_id, "agent_id")
        except KeyExprError as exc:
            raise AgentConfigError(str(exc)) from exc
        if self.rounds < 0:
            raise AgentConfigError(f"rounds must be >= 0, got {self.rounds}")
        if not self.round_timeout_s > 0:
            raise AgentConfigError(f"round_timeout_s must be > 0, got {self.round_timeout_s}")
        if not 0 < self.resend_after_s <= self.round_timeout_s:
            raise AgentConfigError(
                f"resend_after_s must be in (0, round_timeout_s], got {self.resend_after_s}"
            )
        if not self.resend_max_s >= self.resend_after_s:
            raise AgentConfigError(
                f"resend_max_s must be >= resend_after_s ({self.resend_after_s}), "
                f"got {self.resend_max_s}"
            )
        if not (math.isfinite(self.resend_round_factor) and self.resend_round_factor >= 0):
            raise AgentConfigError(
                f"resend_round_factor must be finite and >= 0, got {self.resend_round_factor}"
            )
        if self.flood not in ("all", "new"):
            raise AgentConfigError(f"flood must be 'all' or 'new', got {self.flood!r}")


@dataclass(frozen=True, slots=True, kw_only=True)
class StepInput:
    """What an agent knows at the start of a planning step."""

    step: int
    record: bytes
    neighbours: tuple[str, ...]

    def __post_init__(self) -> None:
        if self.step < 0:
            raise AgentConfigError(f"step must be >= 0, got {self.step}")
        if len(set(self.neighbours)) != len(self.neighbours):
            raise AgentConfigError("neighbours must not repeat an id")


@dataclass(frozen=True, slots=True, kw_only=True)
class PeerStats:
    """Traffic of one agent in one step (payload bytes as put on / taken off the bus)."""

    rounds: int = 0
    messages_sent: int = 0
    bytes_sent: int = 0
    messages_resent: int = 0
    bytes_resent: int = 0
    messages_received: int = 0
    bytes_received: int = 0
    messages_ignored: int = 0
    wall_s: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class StepResult(Generic[D]):
    """An agent's outcome of one step; ``decision`` is None when a round timed out."""

    agent_id: str
    step: int
    decision: D | None
    records: tuple[str, ...]
    missing: tuple[str, ...]
    stats: PeerStats

    @property
    def complete(self) -> bool:
        """Whether every round finished before its deadline."""
        return not self.missing


@dataclass(slots=True)
class _Counters:
    sent: int = 0
    bytes_sent: int = 0
    resent: int = 0
    bytes_resent: int = 0
    received: int = 0
    bytes_received: int = 0
    ignored: int = 0


class TrackingPeer(Generic[D]):
    """One agent's side of the rounds; drive it from one thread (its loop is not shared).

    Round deadlines and re-sends are timed on ``clock`` (the loop's injected clock).
    """

    def __init__(
        self,
        bus: BusPort,
        config: PeerConfig,
        decider: LocalDecider[D],
        clock: Clock = time.monotonic,
    ) -> None:
        self.config = config
        self.decider = decider
        # Only a handled round changes what the pump waits for: one wait, no polling.
        self.loop = OwnerLoop(bus, name=config.agent_id, clock=clock, poll_s=config.round_timeout_s)
        self._book = RoundBook(
            rounds=config.rounds,
            resend_after_s=config.resend_after_s,
            resend_max_s=config.resend_max_s,
            resend_round_factor=config.resend_round_factor,
        )
        self._subscribed: set[str] = set()
        self._count = _Counters()
        self.key = self.key_of(config.agent_id)
        self.publisher: PublisherPort = bus.publisher(self.key, TRACK_QOS)

    def key_of(self, agent_id: str) -> str:
        """The track key of an agent of this fleet."""
        return agent_key(self.config.fleet, agent_id, "track")

    def listen_to(self, neighbours: Iterable[str]) -> None:
        """Subscribe to the track keys of neighbours not yet subscribed to.

        The bus offers no way to drop one subscription, so former neighbours stay
        subscribed; their messages are counted and ignored unless they are neighbours again.
        """
        for n in sorted(set(neighbours) - self._subscribed - {self.config.agent_id}):
            self.loop.subscribe(self.key_of(n), self._take_round)
            self._subscribed.add(n)

    def totals(self) -> PeerStats:
        """Traffic since the peer was made (``rounds`` and ``wall_s`` are not tracked here)."""
        c = self._count
        return PeerStats(
            messages_sent=c.sent,
            bytes_sent=c.bytes_sent,
            messages_resent=c.resent,
            bytes_resent=c.bytes_resent,
            messages_received=c.received,
            bytes_received=c.bytes_received,
            messages_ignored=self._ignored(),
        )

    def service(self) -> None:
        """Handle what arrived while idle: buffer early rounds, answer stalled neighbours."""
        self.loop.drain()

    def run_step(self, job: StepInput) -> StepResult[D]:
        """Run ``rounds`` rounds for ``job`` and decide (or report the missing neighbours)."""
        clock = self.loop.clock
        t0 = clock()
        before = self.totals()
        me = self.config.agent_id
        neighbours = tuple(sorted(set(job.neighbours) - {me}))
        self.listen_to(neighbours)
        known: dict[str, bytes] = {me: job.record}
        fresh: dict[str, bytes] = dict(known)
        missing: tuple[str, ...] = ()
        done = 0
        for k in range(self.config.rounds):
            self._count.ignored += self._book.move_to((job.step, k))
            if not neighbours:
                done = k + 1  # nobody listens for this round and nothing can arrive
                continue
            started = clock()
            self._send(job.step, k, known if self.config.flood == "all" else fresh)
            missing = self._await_round((job.step, k), neighbours)
            if missing:
                break
            self._book.round_took(clock() - started)
            fresh = {}
            for n in neighbours:
                for rid, rec in self._book.take((job.step, k), n).records().items():
                    if rid not in known:
                        known[rid] = rec
                        fresh[rid] = rec
            done = k + 1
        self._count.ignored += self._book.move_to((job.step, self.config.rounds))
        decision = None if missing else self.decider.decide(me, dict(sorted(known.items())))
        after = self.totals()
        stats = PeerStats(
            rounds=done,
            messages_sent=after.messages_sent - before.messages_sent,
            bytes_sent=after.bytes_sent - before.bytes_sent,
            messages_resent=after.messages_resent - before.messages_resent,
            bytes_resent=after.bytes_resent - before.bytes_resent,
            messages_received=after.messages_received - before.messages_received,
            bytes_received=after.bytes_received - before.bytes_received,
            messages_ignored=after.messages_ignored - before.messages_ignored,
            wall_s=clock() - t0,
        )
        return StepResult(
            agent_id=me,
            step=job.step,
            decision=decision,
            records=tuple(sorted(known)),
            missing=missing,
            stats=stats,
        )

    def _ignored(self) -> int:
        """Rounds ignored (duplicates, finished rounds) plus messages the loop rejected."""
        return self._count.ignored + sum(self.loop.rejected.values())

    # --- rounds ---------------------------------------------------------------------------
    def _send(self, step: int, k: int, records: Mapping[str, bytes]) -> None:
        msg = TrackRound.pack(self.config.agent_id, step, k, records)
        payload = encode(msg)
        self.publisher.put(payload)
        self._count.sent += 1
        self._count.bytes_sent += len(payload)
        # Kept with its "stalled" twin, so a re-send needs no re-encoding.
        twin = encode(dataclasses.replace(msg, stalled=True))
        self._book.sent(SentRound(position=(step, k), plain=payload, stalled=twin))

    def _resend(self, position: Position, *, stalled: bool) -> bool:
        """Re-publish this agent's round at ``position`` if it still holds it."""
        payload = self._book.payload(position, stalled=stalled)
        if payload is None:
            return False
        self.publisher.put(payload)
        self._count.resent += 1
        self._count.bytes_resent += len(payload)
        return True

    def _await_round(self, position: Position, neighbours: tuple[str, ...]) -> tuple[str, ...]:
        """Wait for every neighbour's round at ``position``; return those missing at the end.

        The loop's pump waits until a neighbour's round arrives (progress) or the next
        re-send of this stall is due; progress restarts the back-off.
        """
        book, loop = self._book, self.loop
        deadline = loop.clock() + self.config.round_timeout_s
        loop.drain()
        lacking = book.missing(position, neighbours)
        wait_s = book.first_wait_s()
        resend_at = loop.clock() + wait_s
        while lacking:
            now = loop.clock()
            if now >= deadline:
                log.warning(
                    "%s: step %d round %d timed out waiting for %s",
                    self.config.agent_id,
                    *position,
                    ", ".join(lacking),
                )
                return lacking
            if now >= resend_at:
                self._resend(position, stalled=True)
                wait_s = book.next_wait_s(wait_s)
                resend_at = now + wait_s
                continue
            count = len(lacking)

            def progressed(count: int = count) -> bool:
                return len(book.missing(position, neighbours)) < count

            loop.pump(progressed, min(deadline, resend_at) - now)
            still = book.missing(position, neighbours)
            if len(still) < count:  # progress: restart the back-off
                wait_s = book.first_wait_s()
                resend_at = loop.clock() + wait_s
            lacking = still
        return ()

    def _take_round(self, key: str, payload: bytes) -> None:
        """Keep a neighbour's round; answer it if it says its sender is stalled.

        Raises:
            ProtocolError: the payload is not a round, or not one of the key's agent (the
                loop rejects it).
        """
        self._count.received += 1
        self._count.bytes_received += len(payload)
        msg = decode(payload, TrackRound)
        sender = parse_agent_key(key).agent_id
        if msg.agent_id != sender:
            raise FieldError(f"{key} carries a round of {msg.agent_id!r}")
        if msg.stalled:
            self._answer((msg.step, msg.round_index))
        if not self._book.offer(sender, msg):
            self._count.ignored += 1  # a duplicate, or a round already finished

    def _answer(self, position: Position) -> None:
        """Re-send our round at ``position`` to a stalled neighbour (once per interval)."""
        now = self.loop.clock()
        # One answer serves every neighbour that asked meanwhile.
        try:
            if self._book.answer_due(position, now) and self._resend(position, stalled=False):
                self._book.answered(position, now)
        except BusError as exc:  # the link or the session went: the neighbour asks again
            log.info("%s: answer to a stalled round failed: %s", self.config.agent_id, exc)
