"""Recording a fleet's bus: raw messages and derived channels into MCAP, and the live view.

A :class:`Recorder` is the sink side: it owns a :class:`foxglove.Context` with an MCAP
writer and/or a Foxglove WebSocket server on it, one raw channel per bus key (topic = the
key, encoding ``msgpack``, log time = receive time) and a :class:`~recording.view.FleetView`
for the derived channels. A :class:`BusRecorder` feeds it from a Zenoh session: a
subscription to ``tandem/<fleet>/**`` into Zenoh's own FIFO channel (:meth:`Bus.stream
<protocol.bus.Bus.stream>`: Zenoh's threads never take the GIL for a sample, which matters
when the recorder shares a process with a whole fleet) and a liveliness watch into an
:class:`~protocol.port.Inbox`, both drained in batches by one thread every
:data:`DRAIN_PERIOD_S`; the receive time is when that thread takes the message (within
about a drain period of Zenoh's delivery). :func:`run_recorder` is the whole of ``tandem-record``.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections import Counter
from pathlib import Path
from types import TracebackType
from typing import Final

import foxglove
from foxglove.websocket import WebSocketServer

from protocol.bus import Bus, Stream
from protocol.bus_config import BusConfig
from protocol.codec import SCHEMA_VERSION
from protocol.errors import BusError
from protocol.keys import ROOT, agent_resync_key, check_chunk
from protocol.port import Envelope, Inbox
from recording import topics
from recording.errors import RecordingError
from recording.view import GRID_PERIOD_S, FleetView

__all__ = [
    "ANY_FLEET",
    "DEFAULT_LIVE_PORT",
    "BusRecorder",
    "Recorder",
    "fleet_pattern",
    "run_recorder",
]

log = logging.getLogger(__name__)

#: The Foxglove app's default WebSocket port (ws://localhost:8765).
DEFAULT_LIVE_PORT: Final = 8765
#: ``--fleet`` value that records every fleet on the bus.
ANY_FLEET: Final = "*"
#: How long a resync query for a missed start of an agent's deltas waits for the answer.
RESYNC_TIMEOUT_S: Final = 2.0
#: How long the recorder's thread sleeps when nothing is waiting: it wakes once per batch,
#: not once per message (each wake-up is a GIL hand-over in a process full of agents).
DRAIN_PERIOD_S: Final = 0.01
#: Bus messages Zenoh holds for the recorder; a FIFO, so none is ever dropped (a full one
#: would hold up the session's delivery until the recorder caught up).
STREAM_CAPACITY: Final = 65536
_BUS_SCHEMA: Final = foxglove.Schema(name=topics.BUS_SCHEMA, encoding="", data=b"")


def fleet_pattern(fleet: str) -> str:
    """Key expression of everything a fleet publishes (``*``: every fleet)."""
    chunk = fleet if fleet == ANY_FLEET else check_chunk(fleet, "fleet")
    return f"{ROOT}/{chunk}/**"


def _is_bus_channel(channel: foxglove.ChannelDescriptor) -> bool:
    return channel.metadata.get(topics.BUS_METADATA) == "bus"


class Recorder:
    """Writes raw bus messages and the derived channels to MCAP and/or a live server.

    Use as a context manager: the MCAP file is complete (summary, indexes, CRCs) once it
    closes. One thread calls :meth:`take` and :meth:`presence`.

    Args:
        path: the MCAP file to write (None: live view only).
        live: also start a Foxglove WebSocket server with the derived channels.
        host: where the live server listens (localhost by default).
        port: its port (0: any free port, see :attr:`live_port`).
        overwrite: replace an existing file instead of refusing.
        metadata: written to the file as the ``tandem`` metadata record.
        grid_period_s: shortest time between two grids from agents' deltas.

    Raises:
        RecordingError: nothing to do (no file, no live view), the file exists, cannot be
            created, or the live server cannot listen.
    """

    def __init__(
        self,
        path: str | Path | None,
        *,
        live: bool = False,
        host: str = "127.0.0.1",
        port: int = DEFAULT_LIVE_PORT,
        overwrite: bool = False,
        metadata: dict[str, str] | None = None,
        grid_period_s: float = GRID_PERIOD_S,
    ) -> None:
        if path is None and not live:
            raise RecordingError("give a file to record to, or ask for the live view")
        self.path = None if path is None else Path(path)
        self.context = foxglove.Context()
        self.counts: Counter[str] = Counter()
        self._channels: dict[str, foxglove.Channel] = {}
        self._writer: foxglove.MCAPWriter | None = None
        self._server: WebSocketServer | None = None
        self._closed = False
        if self.path is not None:
            if self.path.exists() and not overwrite:
                raise RecordingError(f"{self.path} exists (give another file, or remove it)")
            try:
                self._writer = foxglove.open_mcap(
                    self.path, allow_overwrite=overwrite, context=self.context
                )
            except Exception as exc:  # the SDK raises its own error types for I/O
                raise RecordingError(f"cannot write {self.path}: {exc}") from exc
            info = {"schema_version": str(SCHEMA_VERSION), **(metadata or {})}
            self._writer.write_metadata("tandem", info)
        if live:
            try:
                self._server = foxglove.start_server(
                    name="tandem",
                    host=host,
                    port=port,
                    context=self.context,
                    channel_filter=lambda ch: not _is_bus_channel(ch),
                )
            except Exception as exc:  # RuntimeError from the SDK: address in use, say
                self.close()
                raise RecordingError(f"cannot start the live view on {host}:{port}: {exc}") from exc
        self.view = FleetView(self.context, grid_period_s=grid_period_s)

    @property
    def live_port(self) -> int | None:
        """The live server's port (None without a live view)."""
        return None if self._server is None else self._server.port

    def __enter__(self) -> Recorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def take(self, key: str, payload: bytes, t_ns: int | None = None) -> None:
        """Record one bus message received at ``t_ns`` (now if None) and derive its views."""
        t = time.time_ns() if t_ns is None else t_ns
        channel = self._channels.get(key)
        if channel is None:
            channel = foxglove.Channel(
                key,
                schema=_BUS_SCHEMA,
                message_encoding=topics.BUS_ENCODING,
                context=self.context,
                metadata={topics.BUS_METADATA: "bus", "schema_version": str(SCHEMA_VERSION)},
            )
            self._channels[key] = channel
        channel.log(payload, log_time=t)
        self.counts[key] += 1
        self.view.take(key, payload, t)

    def presence(self, event: str, key: str, t_ns: int | None = None) -> None:
        """Record a liveliness change ('alive' or 'gone') of ``key``."""
        self.view.presence(event, key, time.time_ns() if t_ns is None else t_ns)

    def close(self) -> None:
        """Publish the last grids, finish the file and stop the server (idempotent)."""
        if self._closed:
            return
        self._closed = True
        view = getattr(self, "view", None)
        if view is not None:
            view.flush(time.time_ns())
        if self._writer is not None:
            self._writer.close()
        if self._server is not None:
            self._server.stop()


class BusRecorder:
    """Feeds a :class:`Recorder` from a bus session on one thread; a context manager.

    It fills gaps in an agent's deltas that come from subscribing late (the start of a
    run published before this session was known) with a resync query to the agent; the
    snapshot is recorded on the queryable's key (``.../map/resync``).
    """

    def __init__(self, bus: Bus, recorder: Recorder, *, fleet: str = ANY_FLEET) -> None:
        self.bus = bus
        self.recorder = recorder
        self.pattern = fleet_pattern(fleet)
        self.inbox = Inbox()
        self._samples: Stream | None = None
        self._stop = threading.Event()
        self._resyncs: queue.SimpleQueue[tuple[str, str] | None] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._drain, name="recorder", daemon=True)
        self._querier = threading.Thread(target=self._query, name="recorder-resync", daemon=True)
        #: The first error that recording a message raised (the recording is then not
        #: complete); later messages are still recorded.
        self.failure: BaseException | None = None
        recorder.view.on_gap = self._ask_snapshot

    def __enter__(self) -> BusRecorder:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    def start(self) -> None:
        """Subscribe and start draining."""
        self._samples = self.bus.stream(self.pattern, capacity=STREAM_CAPACITY)
        alive = self.pattern.removesuffix("/**") + "/alive/**"
        self.bus.watch_liveliness(alive, self.inbox, "alive")
        self._thread.start()
        self._querier.start()

    def stop(self) -> None:
        """Record what is waiting, then stop (the bus stays open: its owner closes it)."""
        self._resyncs.put(None)
        self._querier.join(timeout=RESYNC_TIMEOUT_S + 1)
        self._stop.set()
        self._thread.join(timeout=10)
        if self._thread.is_alive():
            log.warning("recording: the recorder's thread did not finish within 10 s")
        dropped = sum(self.inbox.dropped.values())
        if dropped:
            log.warning("recording: %d messages were dropped (the recorder fell behind)", dropped)

    @property
    def dropped(self) -> int:
        """Messages the inbox dropped because the recorder fell behind."""
        return sum(self.inbox.dropped.values())

    def _drain(self) -> None:
        while True:
            stopping = self._stop.is_set()  # read first: one whole pass follows a stop
            busy = self._take_waiting()
            if stopping:
                return
            if not busy:
                self._stop.wait(DRAIN_PERIOD_S)

    def _take_waiting(self) -> bool:
        """Record everything waiting now; whether there was anything."""
        busy = False
        if self._samples is not None:
            while (sample := self._samples.try_recv()) is not None:
                busy = True
                self._record(*sample)
        for envelope in self.inbox.drain():
            busy = True
            self._handle(envelope)
        return busy

    def _record(self, key: str, payload: bytes) -> None:
        try:
            self.recorder.take(key, payload)
        except Exception as exc:  # kept for the owner (a dead drain thread would hide it)
            if self.failure is None:
                log.error("recording: %s could not be recorded: %r", key, exc)
                self.failure = exc

    def _handle(self, envelope: Envelope) -> None:
        if envelope.kind == "sample":
            self._record(envelope.key, envelope.payload)
            return
        try:
            if envelope.kind in ("alive", "gone"):
                self.recorder.presence(envelope.kind, envelope.key)
        except Exception as exc:  # kept for the owner (a dead drain thread would hide it)
            if self.failure is None:
                log.error("recording: %s could not be recorded: %r", envelope.key, exc)
                self.failure = exc

    def _ask_snapshot(self, fleet: str, agent_id: str) -> None:
        self._resyncs.put((fleet, agent_id))

    def _query(self) -> None:
        while (job := self._resyncs.get()) is not None:
            key = agent_resync_key(*job)
            try:
                replies = self.bus.query(key, timeout_s=RESYNC_TIMEOUT_S)
            except BusError as exc:  # the session is closing, or the query was refused
                log.info("recording: resync of %s failed: %s", key, exc)
                continue
            for payload in replies:
                self.inbox.push(Envelope("resync", "sample", key, payload))


def run_recorder(
    config: BusConfig,
    recorder: Recorder,
    stop: threading.Event,
    *,
    fleet: str = ANY_FLEET,
    ready: threading.Event | None = None,
) -> int:
    """Open a session, record until ``stop`` is set, close; return the messages recorded.

    ``ready`` is set once the subscription is declared.

    Raises:
        BusError: the session cannot open.
        ConnectInterruptedError: ``stop`` was set while a client waited for its router.
    """
    with Bus(config, stop=stop) as bus, BusRecorder(bus, recorder, fleet=fleet):
        if ready is not None:
            ready.set()
        stop.wait()
    return sum(recorder.counts.values())
