"""A BusPort without Zenoh: declarations are recorded, deliveries are pushed by the test."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeVar

from protocol.codec import decode
from protocol.errors import BusError
from protocol.messages import Message
from protocol.port import Envelope, EnvelopeKind, Inbox, QosClass

M = TypeVar("M", bound=Message)


def key_matches(key_expr: str, key: str) -> bool:
    """Whether ``key`` is in ``key_expr`` (Zenoh's ``*``: one chunk, ``**``: any chunks)."""
    pattern, chunks = key_expr.split("/"), key.split("/")

    def match(i: int, j: int) -> bool:
        if i == len(pattern):
            return j == len(chunks)
        if pattern[i] == "**":
            return any(match(i + 1, k) for k in range(j, len(chunks) + 1))
        if j == len(chunks):
            return False
        return pattern[i] in ("*", chunks[j]) and match(i + 1, j + 1)

    return match(0, 0)


@dataclass(slots=True)
class FakeQuery:
    """A query delivered by :meth:`FakePort.ask`; records how the owner answered it."""

    key: str
    payload: bytes = b""
    replies: list[bytes] = field(default_factory=list)
    closed: bool = False
    fail: bool = False

    def reply(self, payload: bytes) -> None:
        """Record a reply (BusError if ``fail``: the asker went away)."""
        if self.fail:
            raise BusError(f"the querier of {self.key} is gone")
        self.replies.append(payload)

    def close(self) -> None:
        """Mark the query finished."""
        self.closed = True


@dataclass(slots=True)
class FakePublisher:
    """A publisher that puts through its port."""

    port: FakePort
    key: str
    qos: QosClass

    def put(self, payload: bytes) -> None:
        """Record the put on the port."""
        self.port.put(self.key, payload, self.qos)


class FakePort:
    """Records what an owner declares and puts; the test delivers samples, tokens, queries.

    ``answer`` gives the replies to the owner's own queries (or raises, e.g. BusError);
    ``on_put`` and ``on_token`` let a test play the other side: they run on every put and
    on every token the owner declares (owners declare their token last, once wired).
    """

    def __init__(
        self,
        zid: str = "z0",
        answer: Callable[[str], list[bytes]] | None = None,
        *,
        on_put: Callable[[str, bytes], None] | None = None,
        on_token: Callable[[str], None] | None = None,
    ) -> None:
        self._zid = zid
        self.answer = answer if answer is not None else (lambda selector: [])
        self.on_put = on_put
        self.on_token = on_token
        self.subscriptions: list[tuple[str, Inbox, str]] = []
        self.watches: list[tuple[str, Inbox, str]] = []
        self.queryables: list[tuple[str, Inbox, str]] = []
        self.tokens: list[str] = []
        self.publishers: dict[str, QosClass] = {}
        self.puts: list[tuple[str, bytes]] = []
        self.queries: list[str] = []

    @property
    def zid(self) -> str:
        """The fake session's id."""
        return self._zid

    # -- BusPort --------------------------------------------------------------------------

    def publisher(self, key: str, qos: QosClass) -> FakePublisher:
        """Record a declared publisher."""
        self.publishers.setdefault(key, qos)
        return FakePublisher(self, key, qos)

    def put(self, key: str, payload: bytes, qos: QosClass) -> None:
        """Record a put (and let ``on_put`` answer it)."""
        self.puts.append((key, payload))
        if self.on_put is not None:
            self.on_put(key, payload)

    def subscribe(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        """Record a subscription."""
        self.subscriptions.append((key_expr, inbox, tag))

    def watch_liveliness(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        """Record a liveliness watch."""
        self.watches.append((key_expr, inbox, tag))

    def serve(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        """Record a queryable."""
        self.queryables.append((key_expr, inbox, tag))

    def declare_token(self, key: str) -> None:
        """Record a liveliness token (and let ``on_token`` react)."""
        self.tokens.append(key)
        if self.on_token is not None:
            self.on_token(key)

    def query(
        self, selector: str, *, payload: bytes | None = None, timeout_s: float
    ) -> list[bytes]:
        """Record the query; reply with ``answer(selector)``."""
        self.queries.append(selector)
        return self.answer(selector)

    # -- what the test does ---------------------------------------------------------------

    def deliver(self, key: str, payload: bytes) -> int:
        """Push a sample on ``key`` to every matching subscription; return how many."""
        return self._push(self.subscriptions, "sample", key, payload)

    def join(self, key: str) -> int:
        """Announce a liveliness token ``key`` to every matching watch."""
        return self._push(self.watches, "alive", key)

    def leave(self, key: str) -> int:
        """Withdraw a liveliness token ``key`` from every matching watch."""
        return self._push(self.watches, "gone", key)

    def ask(self, key: str, payload: bytes = b"", *, fail: bool = False) -> FakeQuery:
        """Push a query on ``key`` to the matching queryable; the test inspects the answer."""
        request = FakeQuery(key=key, payload=payload, fail=fail)
        for key_expr, inbox, tag in self.queryables:
            if key_matches(key_expr, key):
                inbox.push(Envelope(tag, "query", key, payload, request))
        return request

    def _push(
        self,
        targets: list[tuple[str, Inbox, str]],
        kind: EnvelopeKind,
        key: str,
        payload: bytes = b"",
    ) -> int:
        hits = [(inbox, tag) for key_expr, inbox, tag in targets if key_matches(key_expr, key)]
        for inbox, tag in hits:
            inbox.push(Envelope(tag, kind, key, payload))
        return len(hits)

    def sent(self, suffix: str, expected: type[M]) -> list[M]:
        """Every put on a key ending with ``suffix``, decoded as ``expected``."""
        return [decode(p, expected) for k, p in self.puts if k.endswith(suffix)]
