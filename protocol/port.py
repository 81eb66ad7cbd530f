"""What an owner sees of the bus: the :class:`BusPort` Protocol and what it delivers.

Services and agents take a :class:`BusPort`, never a Zenoh session: :class:`protocol.bus.Bus`
satisfies it structurally, and a unit test passes a small fake. Everything the bus delivers
arrives as an :class:`Envelope` on an :class:`Inbox` that the owner loop drains (Zenoh
callbacks only enqueue). Nothing here imports ``zenoh``.
"""

from __future__ import annotations

import queue
import threading
from collections import Counter
from typing import Literal, NamedTuple, Protocol

QosClass = Literal["pose", "map", "control", "bulk"]
EnvelopeKind = Literal["sample", "alive", "gone", "query"]


class PendingQuery(Protocol):
    """A query held for the owner loop to answer; :meth:`close` finishes it."""

    @property
    def key(self) -> str:
        """The key expression the query was sent to."""
        ...

    @property
    def payload(self) -> bytes:
        """The querier's payload (empty if none)."""
        ...

    def reply(self, payload: bytes) -> None:
        """Send one reply (BusError if the session or the query is gone)."""
        ...

    def close(self) -> None:
        """Finish the query: the querier's ``get`` returns once every replier closed."""
        ...


class Envelope(NamedTuple):
    """One thing that arrived: a sample, a liveliness change or a query to answer.

    A tuple rather than a dataclass: it is built on Zenoh's threads for every sample, and
    a tuple is the cheapest object to build there.
    """

    tag: str
    kind: EnvelopeKind
    key: str
    payload: bytes = b""
    query: PendingQuery | None = None


#: Envelopes of one key expression that may wait in an Inbox.
MAX_PENDING_PER_KEY = 1024
#: Payload bytes of one key expression that may wait in an Inbox: three of the largest map
#: deltas the codec accepts (16M cells, ~80 MB); one envelope is always admitted, however
#: large, so that the decoder (not the inbox) rejects an oversized one, by its kind.
MAX_PENDING_BYTES_PER_KEY = 256 * 2**20


class Inbox:
    """A thread-safe FIFO of envelopes, filled by callbacks, drained by one owner.

    Bounded per sender: at most ``max_per_key`` envelopes and ``max_bytes_per_key`` payload
    bytes of one key expression wait at a time; more from that key are dropped and counted
    in ``dropped`` (by key), so a flooding sender cannot grow the owner's memory without
    bound while the others still get through. A dropped map delta shows as a gap that the
    receiver repairs by a resync.
    """

    def __init__(
        self,
        max_per_key: int = MAX_PENDING_PER_KEY,
        max_bytes_per_key: int = MAX_PENDING_BYTES_PER_KEY,
    ) -> None:
        if max_per_key < 1 or max_bytes_per_key < 1:
            raise ValueError("an inbox needs room for at least one envelope of one byte per key")
        self.max_per_key = max_per_key
        self.max_bytes_per_key = max_bytes_per_key
        self.dropped: Counter[str] = Counter()
        self._queue: queue.SimpleQueue[Envelope] = queue.SimpleQueue()
        self._pending: Counter[str] = Counter()
        self._bytes: Counter[str] = Counter()
        self._lock = threading.Lock()

    def push(self, envelope: Envelope) -> None:
        """Enqueue, or drop if this sender already has its share waiting (never blocks)."""
        key, size = envelope.key, len(envelope.payload)
        with self._lock:
            waiting = self._pending[key]
            if waiting and (
                waiting >= self.max_per_key or self._bytes[key] + size > self.max_bytes_per_key
            ):
                self.dropped[key] += 1
                return
            self._pending[key] = waiting + 1
            self._bytes[key] += size
        self._queue.put(envelope)

    def _taken(self, envelope: Envelope) -> Envelope:
        key = envelope.key
        with self._lock:
            left = self._pending[key] - 1
            if left:
                self._pending[key] = left
                self._bytes[key] -= len(envelope.payload)
            else:
                del self._pending[key]
                del self._bytes[key]
        return envelope

    def get(self, timeout_s: float | None) -> Envelope | None:
        """The next envelope, or None after ``timeout_s`` (0: do not wait)."""
        try:
            if timeout_s is not None and timeout_s <= 0:
                return self._taken(self._queue.get_nowait())
            return self._taken(self._queue.get(timeout=timeout_s))
        except queue.Empty:
            return None

    def drain(self) -> list[Envelope]:
        """Everything queued now."""
        items: list[Envelope] = []
        while True:
            try:
                items.append(self._taken(self._queue.get_nowait()))
            except queue.Empty:
                return items


class PublisherPort(Protocol):
    """A declared publisher."""

    def put(self, payload: bytes) -> None:
        """Publish one payload (BusError if the session is closed)."""
        ...


class BusPort(Protocol):
    """The part of an open bus session that services and agents use."""

    @property
    def zid(self) -> str:
        """This session's id, as a key chunk (liveliness tokens end with it)."""
        ...

    def publisher(self, key: str, qos: QosClass) -> PublisherPort:
        """Declare (once per key) a publisher with the QoS of ``qos``."""
        ...

    def put(self, key: str, payload: bytes, qos: QosClass) -> None:
        """Publish through the key's publisher (BusError if the session is closed)."""
        ...

    def subscribe(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        """Push every sample on ``key_expr`` to ``inbox`` as ``Envelope(tag, 'sample')``."""
        ...

    def watch_liveliness(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        """Push 'alive'/'gone' envelopes for tokens on ``key_expr`` (current ones included)."""
        ...

    def serve(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        """Push every query on ``key_expr`` to ``inbox`` as ``Envelope(tag, 'query')``."""
        ...

    def declare_token(self, key: str) -> None:
        """Hold a liveliness token until the session closes."""
        ...

    def query(
        self, selector: str, *, payload: bytes | None = None, timeout_s: float
    ) -> list[bytes]:
        """Ask every matching queryable; return the good replies' payloads (BusError)."""
        ...
