"""A :class:`~protocol.port.BusPort` that applies the communication model to one receiver.

:class:`CommPort` wraps the bus session of one endpoint (a vehicle, or the coordinator at
its base station) and delegates everything to it; what the endpoint *receives* passes the
:class:`~sims.comm.CommModel` first:

- samples of its subscriptions: dropped when the link from their sender is down or the
  message is lost, counted by sender in :attr:`CommPort.dropped`; an agent's status
  heartbeat follows the link's state only (it repeats on a wall-clock period and carries a
  random session id, so a draw on it would differ from run to run, and its content changes
  only between iterations: a lost copy would model a delay, nothing more);
- replies to its queries: the query is one round trip with the replier named by the
  selector; a down link answers nothing at once (as Zenoh does when the route is gone),
  a lost reply is dropped and counted;
- liveliness: tokens follow the link's *state*, never its loss (a lease outlives a lost
  packet, not an outage): a token of an endpoint out of reach is withdrawn (an ``alive``
  then ``gone`` envelope, as a lease expiry gives) and comes back when the link does, so
  an owner sees an unreachable coordinator or agent leave and return, as it would over a
  real network. ``presence=False`` passes liveliness through untouched.

Queries *served* by the endpoint pass untouched: a query does not say who asked, so the
asker's port judges the whole round trip.

Positions need no wiring: the port records those its own puts carry (Pose, AgentStatus,
Report of this endpoint) and those it sees arrive, before filtering, on a shared
:class:`~sims.comm.PositionBoard` (what the simulator knows, not what the receiver learns).
When the board is frozen (:meth:`~sims.comm.PositionBoard.freeze`; a team-mode fleet
freezes it at each iteration's team formation) every link is judged from the frozen
positions. Otherwise a put is noted on the board with where everyone was, so a receiver
judges the link as it was when the message left: a vehicle puts its map delta and then
its new pose, and the delta's fate must not depend on which of the two a bus thread
handles first.

The filtering runs on the bus's callback threads: it decides, counts and enqueues, and
never blocks.
"""

from __future__ import annotations

import threading
from collections import Counter, OrderedDict
from collections.abc import Callable, Mapping, Sequence
from typing import Final, Literal

from protocol import keys
from protocol.errors import KeyExprError
from protocol.port import BusPort, Envelope, Inbox, PublisherPort, QosClass
from sims.comm import XY, CommModel, PositionBoard, message_id

__all__ = ["CommPort", "DropCause", "SenderOf", "default_sender"]

#: Names the sender of a key (or query selector); None: nobody known.
SenderOf = Callable[[str], str | None]
DropCause = Literal["down", "lost", "unplaced"]

#: Distinct senders counted one by one in ``dropped``; beyond, they count as OTHER.
MAX_COUNTED_SENDERS: Final = 1024
OTHER: Final = "*other*"
#: (sender, key, message) triples whose copies a port counts; older ones are forgotten.
MAX_COPY_RECORDS: Final = 4096
#: Streams whose payloads carry an endpoint's position.
_POSITION_STREAMS: Final = frozenset(("pose", "status", "report"))
#: Agent streams the coordinator publishes (on the agent's key, for the agent).
_COORD_STREAMS: Final = frozenset(("assign", "route"))


def default_sender(key: str) -> str | None:
    """Who sends on ``key`` by protocol.keys' layout.

    ``agent/<id>/<stream>`` is agent ``id``'s (its ``map/resync`` replies too), except
    ``assign`` and ``route``, which the coordinator puts for it; ``coord/...`` is the
    coordinator's (:data:`protocol.keys.COORD_ID`); a liveliness token is its id's. A key
    outside the layout, or a selector with a wildcard id, names nobody (None).
    """
    parts = key.split("/")
    if len(parts) < 3 or parts[0] != keys.ROOT:
        return None
    where = parts[2]
    if where == "coord":
        return keys.COORD_ID
    if where == "agent" and len(parts) >= 5 and "*" not in parts[3]:
        return keys.COORD_ID if len(parts) == 5 and parts[4] in _COORD_STREAMS else parts[3]
    if where == "alive" and len(parts) == 6 and "*" not in parts[4]:
        return parts[4]
    return None


def _drawn(key: str) -> bool:
    """Whether a sample on ``key`` can be lost at random: all but an agent's status
    heartbeat, which is judged by the link's state alone (see the module)."""
    parts = key.split("/")
    return not (len(parts) == 5 and parts[2] == "agent" and parts[4] == "status")


def _carries_position(key: str) -> bool:
    return key.rsplit("/", 1)[-1] in _POSITION_STREAMS


class _Filter(Inbox):
    """Handed to the inner port for one subscription: judges each sample, then enqueues."""

    def __init__(self, port: CommPort, target: Inbox) -> None:
        super().__init__()
        self._port = port
        self._target = target

    def push(self, envelope: Envelope) -> None:
        """Enqueue ``envelope`` on the owner's inbox if the model delivers it."""
        if self._port.admits(envelope.key, envelope.payload):
            self._target.push(envelope)


class _Observer(Inbox):
    """Handed to the inner port for a subscription that only feeds the board."""

    def __init__(self, board: PositionBoard) -> None:
        super().__init__()
        self._board = board

    def push(self, envelope: Envelope) -> None:
        """Record the position the sample carries; keep nothing."""
        self._board.observe(envelope.payload)


class _Presence(Inbox):
    """Handed to the inner port for one liveliness watch: tokens follow the links' state."""

    def __init__(self, port: CommPort, target: Inbox, tag: str) -> None:
        super().__init__()
        self._port = port
        self._target = target
        self._tag = tag
        self._lock = threading.Lock()
        #: Tokens the bus holds now, with the id that holds each.
        self._held: dict[str, str] = {}
        #: Tokens the owner was told are alive (held, and reachable when last judged).
        self._shown: set[str] = set()

    def push(self, envelope: Envelope) -> None:
        """Pass a token's change on if its holder is reachable (a gone one if it was shown)."""
        try:
            ident = keys.parse_alive_key(envelope.key).ident
        except KeyExprError:
            self._target.push(envelope)  # not a token of the layout: the owner rejects it
            return
        key = envelope.key
        with self._lock:
            if envelope.kind == "alive":
                self._held[key] = ident
                if self._port.reachable(ident):
                    self._shown.add(key)
                    self._target.push(envelope)
            elif envelope.kind == "gone":
                self._held.pop(key, None)
                if key in self._shown:
                    self._shown.discard(key)
                    self._target.push(envelope)
            else:
                self._target.push(envelope)

    def moved(self, endpoint: str) -> None:
        """Judge again the tokens whose link ``endpoint``'s move may have changed (every
        token when the coordinator's place follows its counterpart: see ``host_of``)."""
        me = self._port.endpoint
        every = self._port.host_of is not None
        with self._lock:
            for key, ident in self._held.items():
                if not every and endpoint not in (ident, me):
                    continue
                up = self._port.reachable(ident)
                if up and key not in self._shown:
                    self._shown.add(key)
                    self._target.push(Envelope(self._tag, "alive", key))
                elif not up and key in self._shown:
                    self._shown.discard(key)
                    self._target.push(Envelope(self._tag, "gone", key))
                    self._port.count_outage(ident)


class _Publisher:
    """A declared publisher whose puts the port notes before they leave."""

    def __init__(self, port: CommPort, inner: PublisherPort, key: str) -> None:
        self._port = port
        self._inner = inner
        self._key = key

    def put(self, payload: bytes) -> None:
        """Note the put on the board, then publish."""
        self._port.sending(self._key, payload)
        self._inner.put(payload)


class CommPort:
    """The bus as one endpoint receives it under a communication model.

    Args:
        inner: the endpoint's session (a :class:`protocol.bus.Bus`, or a fake).
        endpoint: who receives: an agent id, or :data:`protocol.keys.COORD_ID`.
        model: the links and losses (shared by the fleet's ports).
        board: where everyone is (shared by the fleet's ports in one process).
        sender_of: who sends on a key when the board has no record of the put (a message
            from a session that is not wrapped, or from another process).
        presence: whether liveliness tokens follow the links' state (see the module).
        observe: key expressions the port subscribes to only to learn positions (e.g.
            ``tandem/<fleet>/agent/*/pose`` in a process that hears no other vehicle).
        host_of: where the coordinator is on a link with a given endpoint: the id of the
            endpoint hosting it for that counterpart (team mode: the counterpart's team
            leader, Dewan et al. 2013 §IV), or None for the coordinator's own place on the
            board. None: always its own place.

    Attributes:
        dropped: messages and replies dropped, by sender.
        causes: the same drops by cause: the link was ``down``, the message ``lost``, or
            an end had no position yet (``unplaced``).
        by_stream: the same drops by the key's last chunk (``map``, ``report``, ``status``,
            ``assign``, ``snapshot``, ...): replies to idle run-state queries and re-sent
            orders come on a wall-clock period, so their drop counts can vary from run to
            run; the others do not.
        outages: tokens withdrawn because their holder went out of reach, by holder.
        unattributed: samples and queries that passed unjudged because no sender could be
            named (see ``sender_of``).
    """

    def __init__(
        self,
        inner: BusPort,
        *,
        endpoint: str,
        model: CommModel,
        board: PositionBoard,
        sender_of: SenderOf = default_sender,
        presence: bool = True,
        observe: Sequence[str] = (),
        host_of: SenderOf | None = None,
    ) -> None:
        self.inner = inner
        self.host_of = host_of
        self.endpoint = keys.check_chunk(endpoint, "endpoint")
        self.model = model
        self.board = board
        self.sender_of = sender_of
        self.dropped: Counter[str] = Counter()
        self.causes: Counter[DropCause] = Counter()
        self.by_stream: Counter[str] = Counter()
        self.outages: Counter[str] = Counter()
        self.unattributed = 0
        self._lock = threading.Lock()
        self._copies: OrderedDict[tuple[str, str, bytes], int] = OrderedDict()
        self._presence_filters: list[_Presence] = []
        self._presence = presence and model.spec.needs_positions
        if self._presence:
            board.add_listener(self._moved)
        for key_expr in observe:
            inner.subscribe(key_expr, _Observer(board), f"comm-observe:{key_expr}")

    def close(self) -> None:
        """Stop following the board (the inner session is the caller's to close)."""
        self.board.remove_listener(self._moved)

    # -- BusPort --------------------------------------------------------------------------

    @property
    def zid(self) -> str:
        """The inner session's id."""
        return self.inner.zid

    def publisher(self, key: str, qos: QosClass) -> PublisherPort:
        """The inner publisher, with its puts noted on the board."""
        return _Publisher(self, self.inner.publisher(key, qos), key)

    def put(self, key: str, payload: bytes, qos: QosClass) -> None:
        """Note the put on the board, then publish through the inner session."""
        self.sending(key, payload)
        self.inner.put(key, payload, qos)

    def subscribe(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        """Subscribe on the inner session; only what the model delivers reaches ``inbox``."""
        target = inbox if self.model.spec.ideal else _Filter(self, inbox)
        self.inner.subscribe(key_expr, target, tag)

    def watch_liveliness(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        """Watch on the inner session; tokens follow the links' state unless presence=False."""
        if not self._presence:
            self.inner.watch_liveliness(key_expr, inbox, tag)
            return
        watch = _Presence(self, inbox, tag)
        with self._lock:
            self._presence_filters.append(watch)
        self.inner.watch_liveliness(key_expr, watch, tag)

    def serve(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        """Serve on the inner session, unfiltered (the asker's port judges the round trip)."""
        self.inner.serve(key_expr, inbox, tag)

    def declare_token(self, key: str) -> None:
        """Declare on the inner session."""
        self.inner.declare_token(key)

    def query(
        self, selector: str, *, payload: bytes | None = None, timeout_s: float
    ) -> list[bytes]:
        """Ask through the inner session if the replier is reachable; drop lost replies."""
        replier = self.sender_of(selector)
        if replier is None and not self.model.spec.ideal:
            with self._lock:
                self.unattributed += 1
        if (
            self.model.spec.ideal
            or replier is None
            or replier == self.endpoint
            or self._same_host(replier)
        ):
            return self.inner.query(selector, payload=payload, timeout_s=timeout_s)
        if self.model.spec.needs_positions:
            cause = self._link_cause(replier, self.board.link_positions())
            if cause is not None:
                self._count(replier, cause, selector)
                return []
        replies = self.inner.query(selector, payload=payload, timeout_s=timeout_s)
        kept = []
        for reply in replies:
            if self._lost(replier, selector, message_id(reply)):
                self._count(replier, "lost", selector)
            else:
                kept.append(reply)
        return kept

    # -- the model ------------------------------------------------------------------------

    def sending(self, key: str, payload: bytes) -> None:
        """Record a put of this endpoint: the position it carries, and where it left from."""
        spec = self.model.spec
        if not spec.needs_positions:
            return
        if _carries_position(key):
            self.board.observe(payload, authoritative=True)
        self.board.note_send(key, message_id(payload), self.endpoint)

    def admits(self, key: str, payload: bytes) -> bool:
        """Whether a sample on ``key`` reaches this endpoint (counted if not)."""
        spec = self.model.spec
        if spec.ideal:
            return True
        mid: bytes | None = None
        record = None
        if spec.needs_positions:
            if _carries_position(key):
                self.board.observe(payload)
            mid = message_id(payload)
            record = self.board.sent(key, mid)
        sender = record.sender if record is not None else self.sender_of(key)
        if sender is None:
            with self._lock:
                self.unattributed += 1
            return True
        if sender == self.endpoint or self._same_host(sender):
            return True
        if spec.needs_positions:
            positions: Mapping[str, XY]
            if self.board.frozen:
                positions = self.board.link_positions()
            elif record is not None:
                positions = record.positions
            else:
                positions = self.board.positions()
            cause = self._link_cause(sender, positions)
            if cause is not None:
                self._count(sender, cause, key)
                return False
        if spec.loss > 0.0 and _drawn(key) and self._lost(sender, key, mid or message_id(payload)):
            self._count(sender, "lost", key)
            return False
        return True

    def reachable(self, other: str) -> bool:
        """Whether the link to ``other`` is up now (always to this endpoint itself)."""
        if other == self.endpoint:
            return True
        return self._link_cause(other, self.board.link_positions()) is None

    def count_outage(self, holder: str) -> None:
        """Count a token withdrawn because ``holder`` went out of reach."""
        with self._lock:
            self.outages[self._bounded(self.outages, holder)] += 1

    def rejudge(self) -> None:
        """Judge every liveliness token again (the coordinator's hosts changed)."""
        self._moved(self.endpoint)

    def _same_host(self, other: str) -> bool:
        """Whether ``other`` and this endpoint run on one host (a team leader and the
        coordinator it hosts): nothing between them crosses a radio link."""
        return self._place(other, self.endpoint) == self._place(self.endpoint, other)

    def _place(self, endpoint: str, counterpart: str) -> str:
        """Whose position is ``endpoint``'s on its link with ``counterpart``."""
        if endpoint == keys.COORD_ID and self.host_of is not None:
            return self.host_of(counterpart) or endpoint
        return endpoint

    def _link_cause(self, other: str, positions: Mapping[str, XY]) -> DropCause | None:
        a = positions.get(self._place(other, self.endpoint))
        b = positions.get(self._place(self.endpoint, other))
        if a is None or b is None:
            return "unplaced"
        return None if self.model.link_up(a, b) else "down"

    def _lost(self, sender: str, key: str, mid: bytes) -> bool:
        with self._lock:
            slot = (sender, key, mid)
            copy = self._copies.get(slot, 0)
            self._copies[slot] = copy + 1
            self._copies.move_to_end(slot)
            while len(self._copies) > MAX_COPY_RECORDS:
                self._copies.popitem(last=False)
        return self.model.lost(sender, self.endpoint, key, mid, copy)

    def _count(self, sender: str, cause: DropCause, key: str) -> None:
        with self._lock:
            self.dropped[self._bounded(self.dropped, sender)] += 1
            self.causes[cause] += 1
            self.by_stream[self._bounded(self.by_stream, key.rsplit("/", 1)[-1])] += 1

    @staticmethod
    def _bounded(counter: Counter[str], name: str) -> str:
        return name if name in counter or len(counter) < MAX_COUNTED_SENDERS else OTHER

    def _moved(self, endpoint: str) -> None:
        with self._lock:
            watches = list(self._presence_filters)
        for watch in watches:
            watch.moved(endpoint)
