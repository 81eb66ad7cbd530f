"""The Zenoh adapter: the one module of tandem that imports ``zenoh``.

It opens sessions (router, client or peer; explicit endpoints; multicast scouting off
unless asked for; a link lease; shared memory on or off), publishes with a QoS chosen per
stream, and turns every subscription, liveliness change and query into an
:class:`Envelope` pushed on an :class:`Inbox`. Zenoh callbacks run on Zenoh's threads and
must not block (zenoh-python documentation, "Handlers"), so they only enqueue: the owner
loop drains the inbox and does the work.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from types import TracebackType
from typing import Final

import zenoh

from protocol.bus_config import BusConfig
from protocol.errors import BusError, ConnectInterruptedError
from protocol.polling import wait_until
from protocol.port import Envelope, EnvelopeKind, Inbox, QosClass

__all__ = [
    "QOS",
    "Bus",
    "Envelope",
    "EnvelopeKind",
    "Inbox",
    "Publisher",
    "Qos",
    "QosClass",
    "Request",
    "Stream",
    "zenoh_config",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True, kw_only=True)
class Qos:
    """Delivery settings of one stream."""

    priority: zenoh.Priority
    congestion: zenoh.CongestionControl
    reliable: bool
    express: bool


def _reliable(priority: zenoh.Priority) -> Qos:
    """A stream that is reliable and blocks rather than drops, at ``priority``."""
    return Qos(
        priority=priority, congestion=zenoh.CongestionControl.BLOCK, reliable=True, express=False
    )


#: Poses are latest-wins: dropped under congestion, sent at once. Map deltas and control
#: traffic (status, assignments, reports) are reliable and block rather than drop, with
#: control above data so an assignment never waits behind a large map delta.
QOS: Final[dict[QosClass, Qos]] = {
    "pose": Qos(
        priority=zenoh.Priority.DATA_HIGH,
        congestion=zenoh.CongestionControl.DROP,
        reliable=False,
        express=True,
    ),
    "map": _reliable(zenoh.Priority.DATA),
    "control": _reliable(zenoh.Priority.INTERACTIVE_HIGH),
    "bulk": _reliable(zenoh.Priority.DATA_LOW),
}


def zenoh_config(config: BusConfig, *, connect_timeout_ms: int = -1) -> zenoh.Config:
    """Build the Zenoh configuration (a ``--config`` file is the base, flags override).

    ``connect_timeout_ms`` bounds how long opening waits for the connect endpoints
    (-1: forever).

    Raises:
        BusError: the ``--config`` file or a setting is not valid for Zenoh.
    """
    try:
        conf = zenoh.Config.from_file(config.config_file) if config.config_file else zenoh.Config()
        conf.insert_json5("mode", json.dumps(config.mode))
        if config.connect:
            conf.insert_json5("connect/endpoints", json.dumps(list(config.connect)))
            # Clients and peers retry forever (DESIGN.md "Bus").
            conf.insert_json5("connect/timeout_ms", str(connect_timeout_ms))
            conf.insert_json5("connect/exit_on_failure", "false")
        if config.listen:
            conf.insert_json5("listen/endpoints", json.dumps(list(config.listen)))
        conf.insert_json5("scouting/multicast/enabled", json.dumps(bool(config.multicast_scouting)))
        if config.lease_s is not None:
            conf.insert_json5("transport/link/tx/lease", str(round(config.lease_s * 1000)))
        if config.shared_memory is not None:
            conf.insert_json5("transport/shared_memory/enabled", json.dumps(config.shared_memory))
    except zenoh.ZError as exc:
        raise BusError(f"invalid Zenoh configuration: {exc}") from exc
    return conf


class Request:
    """A query held for the owner loop to answer (Zenoh finalises it on :meth:`close`)."""

    def __init__(self, query: zenoh.Query) -> None:
        self._query = query
        self.key = str(query.key_expr)
        payload = query.payload
        self.payload = b"" if payload is None else payload.to_bytes()

    def reply(self, payload: bytes) -> None:
        """Send one reply (BusError if the session or the query is gone)."""
        try:
            self._query.reply(self._query.key_expr, payload)
        except zenoh.ZError as exc:
            raise BusError(f"cannot reply to a query on {self.key}: {exc}") from exc

    def close(self) -> None:
        """Finish the query: the querier's ``get`` returns once every replier closed."""
        try:
            self._query.drop()  # type: ignore[no-untyped-call]  # stub lacks annotations
        except zenoh.ZError as exc:  # already finalised with its session: nothing left to do
            log.debug("query on %s could not be dropped: %s", self.key, exc)


class Stream:
    """One subscription drained straight from Zenoh's own channel, for one consumer thread.

    Samples wait in a Zenoh FIFO (or ring) channel on the Rust side, so Zenoh's threads never
    take the GIL for them; the consumer pays for each sample when it takes it. This is the
    fast path for a single high-rate stream (poses, map deltas into a logger); an owner that
    multiplexes many sources uses an :class:`Inbox` instead.
    """

    def __init__(self, subscriber: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]]) -> None:
        self._subscriber = subscriber

    def recv(self) -> tuple[str, bytes]:
        """Block until a sample arrives; return (key, payload)."""
        sample = self._subscriber.recv()
        return str(sample.key_expr), sample.payload.to_bytes()

    def try_recv(self) -> tuple[str, bytes] | None:
        """A sample if one is waiting, else None."""
        sample = self._subscriber.try_recv()
        if sample is None:
            return None
        return str(sample.key_expr), sample.payload.to_bytes()

    def recv_within(self, timeout_s: float, poll_s: float = 0.001) -> tuple[str, bytes] | None:
        """A sample within ``timeout_s`` (Zenoh channels have no timed receive: polls)."""
        deadline = time.monotonic() + timeout_s
        while True:
            item = self.try_recv()
            if item is not None or time.monotonic() >= deadline:
                return item
            time.sleep(poll_s)


@dataclass(slots=True)
class Publisher:
    """A declared publisher with the stream's QoS."""

    _publisher: zenoh.Publisher
    key: str

    def put(self, payload: bytes) -> None:
        """Publish one payload (BusError if the session is closed)."""
        try:
            self._publisher.put(payload)
        except zenoh.ZError as exc:
            raise BusError(f"cannot publish on {self.key}: {exc}") from exc

    def matched(self) -> bool:
        """Whether at least one remote subscriber is known."""
        status: object = self._publisher.matching_status
        # The stub says bool; zenoh 1.x returns a MatchingStatus with a .matching flag.
        return bool(getattr(status, "matching", status))


@dataclass(slots=True)
class _Handles:
    items: list[object] = field(default_factory=list)


#: How long one attempt of a client to reach its router lasts before signals are looked at.
CONNECT_ATTEMPT_MS = 500


def _open(config: BusConfig, stop: threading.Event | None) -> zenoh.Session:
    """``zenoh.open`` in attempts of CONNECT_ATTEMPT_MS for a client, so a stop is seen.

    zenoh.open of a client blocks inside Zenoh until a router answers, and Python runs signal
    handlers only between attempts; clients retry forever (DESIGN.md "Bus") unless stopped.
    """
    if config.mode != "client" or not config.connect:
        try:
            return zenoh.open(zenoh_config(config))
        except zenoh.ZError as exc:
            raise BusError(f"cannot open a {config.mode} session: {exc}") from exc
    waited = False
    while True:
        if stop is not None and stop.is_set():
            raise ConnectInterruptedError(f"stopped while waiting for {', '.join(config.connect)}")
        try:
            return zenoh.open(zenoh_config(config, connect_timeout_ms=CONNECT_ATTEMPT_MS))
        except zenoh.ZError as exc:
            if "connect" not in str(exc).lower():
                raise BusError(f"cannot open a client session: {exc}") from exc
            if not waited:
                log.warning("waiting for a router at %s ...", ", ".join(config.connect))
                waited = True


class Bus:
    """An open Zenoh session; use as a context manager so it is always closed.

    It satisfies :class:`protocol.port.BusPort`, the part that services and agents use.
    """

    def __init__(self, config: BusConfig, *, stop: threading.Event | None = None) -> None:
        """Open the session; a client retries until its router answers or ``stop`` is set.

        Raises:
            BusError: the configuration is invalid or a router/peer session cannot open.
            ConnectInterruptedError: ``stop`` was set while a client waited for its router.
        """
        self.config = config
        self._session = _open(config, stop)
        self._handles = _Handles()
        self._publishers: dict[str, Publisher] = {}
        self._closed = False

    def __enter__(self) -> Bus:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def zid(self) -> str:
        """This session's Zenoh id, as a key chunk."""
        return str(self._session.zid())

    def close(self) -> None:
        """Undeclare everything and close the session (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for handle in reversed(self._handles.items):
            undeclare = getattr(handle, "undeclare", None)
            if undeclare is not None:
                try:
                    undeclare()
                except zenoh.ZError as exc:  # already gone with a dead link: nothing to do
                    log.debug("undeclare failed: %s", exc)
        self._handles.items.clear()
        self._session.close()  # type: ignore[no-untyped-call]  # stub lacks annotations

    def publisher(self, key: str, qos: QosClass) -> Publisher:
        """Declare (once per key) a publisher with the QoS of ``qos``."""
        if key not in self._publishers:
            q = QOS[qos]
            pub = self._session.declare_publisher(
                key,
                priority=q.priority,
                congestion_control=q.congestion,
                express=q.express,
                reliability=zenoh.Reliability.RELIABLE
                if q.reliable
                else zenoh.Reliability.BEST_EFFORT,
            )
            self._handles.items.append(pub)
            self._publishers[key] = Publisher(pub, key)
        return self._publishers[key]

    def put(self, key: str, payload: bytes, qos: QosClass) -> None:
        """Publish through the key's publisher."""
        self.publisher(key, qos).put(payload)

    def subscribe(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        """Push every sample on ``key_expr`` to ``inbox`` as ``Envelope(tag, 'sample')``."""

        def on_sample(sample: zenoh.Sample) -> None:
            inbox.push(Envelope(tag, "sample", str(sample.key_expr), sample.payload.to_bytes()))

        self._handles.items.append(self._session.declare_subscriber(key_expr, on_sample))

    def stream(self, key_expr: str, *, capacity: int = 65536, latest_only: bool = False) -> Stream:
        """Subscribe into a Zenoh channel: FIFO, or a ring keeping the newest ``capacity``.

        A full FIFO channel blocks Zenoh's delivery for the whole session, so a stream whose
        consumer may fall behind (poses) should be a ring (``latest_only=True``).
        """
        handler: zenoh.handlers.RingChannel[zenoh.Sample] | zenoh.handlers.FifoChannel[zenoh.Sample]
        if latest_only:
            handler = zenoh.handlers.RingChannel(capacity)
        else:
            handler = zenoh.handlers.FifoChannel(capacity)
        subscriber = self._session.declare_subscriber(key_expr, handler)
        self._handles.items.append(subscriber)
        return Stream(subscriber)

    def declare_token(self, key: str) -> None:
        """Hold a liveliness token until the session closes."""
        self._handles.items.append(self._session.liveliness().declare_token(key))

    def watch_liveliness(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        """Push 'alive'/'gone' envelopes for tokens on ``key_expr`` (current ones included)."""

        def on_change(sample: zenoh.Sample) -> None:
            kind: EnvelopeKind = "alive" if sample.kind == zenoh.SampleKind.PUT else "gone"
            inbox.push(Envelope(tag=tag, kind=kind, key=str(sample.key_expr)))

        sub = self._session.liveliness().declare_subscriber(key_expr, on_change, history=True)
        self._handles.items.append(sub)

    def serve(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        """Declare a queryable whose queries reach ``inbox`` to be answered by the owner."""

        def on_query(query: zenoh.Query) -> None:
            request = Request(query)
            inbox.push(Envelope(tag=tag, kind="query", key=request.key, query=request))

        self._handles.items.append(self._session.declare_queryable(key_expr, on_query))

    def query(
        self, selector: str, *, payload: bytes | None = None, timeout_s: float
    ) -> list[bytes]:
        """Ask every matching queryable; return the good replies' payloads.

        Raises:
            BusError: Zenoh refused the query (e.g. the session is closed).
        """
        out: list[bytes] = []
        try:
            replies = self._session.get(selector, payload=payload, timeout=timeout_s)
            for reply in replies:
                if reply.ok is not None:
                    out.append(reply.ok.payload.to_bytes())
                elif reply.err is not None:
                    # A timeout is an answer too (nobody replied in time): the caller sees an
                    # empty list and asks again; only other errors are worth a warning.
                    text = reply.err.payload.to_string()
                    level = logging.INFO if text == "Timeout" else logging.WARNING
                    log.log(level, "query %s answered with an error: %s", selector, text)
        except zenoh.ZError as exc:
            raise BusError(f"query {selector!r} failed: {exc}") from exc
        return out

    def wait_matched(self, publishers: Sequence[Publisher], timeout_s: float) -> bool:
        """Wait (polling, with a deadline) until every publisher has a remote subscriber."""
        return wait_until(lambda: all(p.matched() for p in publishers), timeout_s)
