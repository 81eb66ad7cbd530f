"""The simulated communication model: links up or down by range and line of sight, and loss.

DESIGN.md "Communication model"; issue 11 (Dewan et al. 2013 §IV: communication between
vehicles cannot be guaranteed as they spread through a building). This module is the pure
core: a :class:`CommSpec` parsed from the ``--comm`` string, a :class:`CommModel` that says
whether a link between two points is up and whether one message crossing it is lost, and a
:class:`PositionBoard` that holds every endpoint's position. :mod:`sims.comm_port` applies
them to what one receiver gets from the bus.

Grammar of the ``--comm`` string (whitespace around words is ignored)::

    spec   := "ideal" | option ("," option)*
    option := "range:" R      R: metres, a finite number > 0; the link is up within R
            | "los"           the link needs line of sight through the walls of the grid
            | "loss:" P       P: probability in [0, 1) that one message on an up link is lost

Each option appears at most once, in any order; ``range:8,los,loss:0.1`` is all three.

A loss decision is a function of (seed, sender, receiver, key, message id, copy number) and
nothing else: the message id is a digest of the payload and the copy number counts the same
payload from the same sender on the same key at this receiver. Counting messages per pair
instead would make every later decision on a key depend on how many timing-driven copies
came before it (a coordinator re-sends an unanswered order, agents repeat their status on
a wall-clock period), so one late re-send would change the fate of every message after it.
An agent's status heartbeat is judged by the link's state only (:mod:`sims.comm_port`).

Links are judged from the board's positions; a fleet in one process freezes them at each
iteration's team formation (:meth:`PositionBoard.freeze`), so that which vehicle's drive a
thread is in the middle of when a message leaves does not decide the link (docs/comm.md
"Determinism").
"""

from __future__ import annotations

import hashlib
import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from coordinator.visibility import line_of_sight
from protocol import codec
from protocol.errors import ProtocolError
from protocol.grid import GridGeometry
from protocol.messages import AgentStatus, Message, Pose, Report
from sims.errors import SimError

__all__ = [
    "CommError",
    "CommModel",
    "CommSpec",
    "CommSpecError",
    "PositionBoard",
    "SendRecord",
    "message_id",
]

XY = tuple[float, float]
BoolArray = npt.NDArray[np.bool_]

#: Sends remembered by a board (the positions each was sent from); older ones are forgotten.
MAX_SEND_RECORDS: Final = 4096
#: Line-of-sight answers cached by a model (cell pairs); the cache is emptied when full.
MAX_SIGHT_CACHE: Final = 1 << 16


class CommError(SimError):
    """The communication model was given something it cannot use."""


class CommSpecError(CommError):
    """A ``--comm`` string does not follow the grammar; the message says what is wrong."""


def _number(word: str, text: str) -> float:
    name, _, value = word.partition(":")
    try:
        number = float(value)
    except ValueError:
        raise CommSpecError(
            f"{name} in {text!r} needs a number, e.g. {name}:8, got {word!r}"
        ) from None
    if math.isnan(number):
        raise CommSpecError(f"{name} in {text!r} must be a number, got NaN")
    return number


@dataclass(frozen=True, slots=True, kw_only=True)
class CommSpec:
    """What links are like: a range (None: unlimited), line of sight, a loss probability.

    The default is the ideal network: every link up, nothing lost.
    """

    range_m: float | None = None
    los: bool = False
    loss: float = 0.0

    def __post_init__(self) -> None:
        if self.range_m is not None and not (math.isfinite(self.range_m) and self.range_m > 0):
            raise CommSpecError(f"range must be a finite number of metres > 0, got {self.range_m}")
        if not (math.isfinite(self.loss) and 0.0 <= self.loss < 1.0):
            raise CommSpecError(
                f"loss must be a probability in [0, 1) (1 would lose everything), got {self.loss}"
            )

    @classmethod
    def parse(cls, text: str) -> CommSpec:
        """Read ``ideal | range:R | range:R,loss:P | ...`` (the module's grammar).

        Raises:
            CommSpecError: an empty string, an unknown or repeated word, a bad number.
        """
        if not isinstance(text, str) or not text.strip():
            raise CommSpecError("a comm spec is 'ideal' or options such as 'range:8,loss:0.1'")
        words = [w.strip() for w in text.split(",")]
        if words == ["ideal"]:
            return cls()
        found: dict[str, float | bool] = {}
        for word in words:
            name = word.partition(":")[0]
            if name == "ideal":
                raise CommSpecError(f"'ideal' takes no other options, got {text!r}")
            if name not in ("range", "loss", "los"):
                raise CommSpecError(
                    f"unknown word {word!r} in {text!r}: use ideal, range:R, los or loss:P"
                )
            if name in found:
                raise CommSpecError(f"{name} is given twice in {text!r}")
            if name == "los":
                if word != "los":
                    raise CommSpecError(f"los takes no value, got {word!r} in {text!r}")
                found[name] = True
            else:
                found[name] = _number(word, text)
        range_m = found.get("range")
        return cls(
            range_m=None if range_m is None else float(range_m),
            los=bool(found.get("los", False)),
            loss=float(found.get("loss", 0.0)),
        )

    @property
    def ideal(self) -> bool:
        """Whether every link is up and nothing is lost."""
        return not self.needs_positions and self.loss == 0.0

    @property
    def needs_positions(self) -> bool:
        """Whether a link's state depends on where its two ends are."""
        return self.range_m is not None or self.los

    def __str__(self) -> str:
        """The canonical ``--comm`` string (``parse(str(spec)) == spec``)."""
        if self.ideal:
            return "ideal"
        words = [] if self.range_m is None else [f"range:{self.range_m!r}"]
        words += ["los"] if self.los else []
        words += [f"loss:{self.loss!r}"] if self.loss else []
        return ",".join(words)


def message_id(payload: bytes) -> bytes:
    """A 16-byte digest of a payload: equal payloads, equal ids, in every process."""
    return hashlib.blake2b(payload, digest_size=16).digest()


class CommModel:
    """Decides links and losses for a :class:`CommSpec` (no bus, no clock, no global RNG).

    Args:
        spec: the links' range, line of sight and loss.
        seed: the run's seed; it alone makes the losses of a run (>= 0).
        blocked: ``[iy, ix]`` cells that block the radio's line of sight (walls); needed
            with ``spec.los``.
        geometry: the grid ``blocked`` is on; needed with ``spec.los``.
    """

    def __init__(
        self,
        spec: CommSpec,
        *,
        seed: int,
        blocked: BoolArray | None = None,
        geometry: GridGeometry | None = None,
    ) -> None:
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise CommError(f"seed must be an integer >= 0, got {seed!r}")
        if spec.los:
            if blocked is None or geometry is None:
                raise CommError("line of sight (los) needs the blocked grid and its geometry")
            if blocked.dtype != np.bool_ or blocked.shape != (geometry.height, geometry.width):
                raise CommError(
                    f"blocked must be a bool array of shape {(geometry.height, geometry.width)} "
                    f"(height, width of the geometry), got {blocked.dtype} {blocked.shape}"
                )
        self.spec = spec
        self.seed = seed
        self._blocked = blocked
        self._geometry = geometry
        self._prefix = f"{seed}\0".encode()
        self._sight: dict[tuple[tuple[int, int], tuple[int, int]], bool] = {}
        self._sight_lock = threading.Lock()

    def link_up(self, a: XY | None, b: XY | None) -> bool:
        """Whether the link between endpoints at ``a`` and ``b`` is up (symmetric).

        With neither range nor line of sight every link is up, placed or not; otherwise an
        endpoint whose position is unknown (None) is out of reach.
        """
        if not self.spec.needs_positions:
            return True
        if a is None or b is None:
            return False
        if self.spec.range_m is not None and math.dist(a, b) > self.spec.range_m:
            return False
        return not self.spec.los or self._in_sight(a, b)

    def _in_sight(self, a: XY, b: XY) -> bool:
        """Line of sight between the cells of ``a`` and ``b``; off the grid is out of sight."""
        geo, blocked = self._geometry, self._blocked
        if geo is None or blocked is None:  # checked in __init__ whenever los is set
            raise CommError("line of sight needs the blocked grid")
        # Ordered so that a->b and b->a are one question (the sampled segment is the same).
        ca, cb = sorted((geo.world_to_cell(*a), geo.world_to_cell(*b)))
        if not (geo.contains(*ca) and geo.contains(*cb)):
            return False
        with self._sight_lock:
            known = self._sight.get((ca, cb))
        if known is not None:
            return known
        reach = math.hypot(cb[0] - ca[0], cb[1] - ca[1]) + 1.0  # range is not the question
        seen = bool(line_of_sight(blocked, [ca], [cb], range_cells=reach)[0, 0])
        with self._sight_lock:
            if len(self._sight) >= MAX_SIGHT_CACHE:
                self._sight.clear()
            self._sight[(ca, cb)] = seen
        return seen

    def draw(self, sender: str, receiver: str, key: str, mid: bytes, copy: int) -> float:
        """The message's uniform number in [0, 1): a digest of everything that names it."""
        parts = f"{sender}\0{receiver}\0{key}\0".encode()
        digest = hashlib.blake2b(
            self._prefix + parts + mid + copy.to_bytes(8, "little"), digest_size=8
        ).digest()
        return int.from_bytes(digest, "little") / 2.0**64

    def lost(self, sender: str, receiver: str, key: str, mid: bytes, copy: int) -> bool:
        """Whether this copy of message ``mid`` from ``sender`` to ``receiver`` is lost."""
        if self.spec.loss == 0.0:
            return False
        return self.draw(sender, receiver, key, mid, copy) < self.spec.loss


@dataclass(frozen=True, slots=True)
class SendRecord:
    """Who put a message and where every endpoint was at that moment."""

    sender: str
    positions: Mapping[str, XY]


#: Told the endpoint whose position changed.
MoveListener = Callable[[str], None]


class PositionBoard:
    """Every endpoint's current position, and where recent messages were sent from.

    Thread-safe: bus callbacks of many sessions read and write it. A position carries the
    stamp of the message it came from and only a stamp at least as new replaces it, so a
    pose that arrives late never moves an endpoint back. Listeners are told of every change
    (outside the board's lock).

    Args:
        initial: endpoints placed before any message (the vehicles' starts, the
            coordinator's base station).
    """

    def __init__(self, initial: Mapping[str, XY] | None = None) -> None:
        self._lock = threading.Lock()
        self._where: dict[str, tuple[float, float, float]] = {}
        self._sends: OrderedDict[tuple[str, bytes], SendRecord] = OrderedDict()
        self._listeners: list[MoveListener] = []
        #: Where links are judged from while frozen (None: the current positions).
        self._frozen: dict[str, XY] | None = None
        for endpoint, (x_m, y_m) in (initial or {}).items():
            self.place(endpoint, x_m, y_m)

    def place(
        self,
        endpoint: str,
        x_m: float,
        y_m: float,
        *,
        stamp_s: float = -math.inf,
        authoritative: bool = True,
    ) -> bool:
        """Put ``endpoint`` at ``(x_m, y_m)``; True if that moved it.

        A position that is not ``authoritative`` (one read off a message that arrived, which
        may be late) is ignored when the board holds a newer stamp; an authoritative one (the
        endpoint's own put, or the caller's) always replaces, so a vehicle restarted with
        its clock at zero is followed.
        """
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            raise CommError(f"position of {endpoint!r} must be finite, got ({x_m}, {y_m})")
        with self._lock:
            old = self._where.get(endpoint)
            if old is not None and not authoritative and stamp_s < old[2]:
                return False
            self._where[endpoint] = (x_m, y_m, stamp_s)
            moved = old is None or (old[0], old[1]) != (x_m, y_m)
            # Frozen, a move changes no link until the next freeze (which tells the listeners).
            frozen = self._frozen is not None and endpoint in self._frozen
            listeners = list(self._listeners) if moved and not frozen else []
        for listener in listeners:
            listener(endpoint)
        return moved

    def observe(self, payload: bytes, *, authoritative: bool = False) -> bool:
        """Record the position a Pose, AgentStatus or Report carries; True if it moved one.

        ``authoritative``: the payload is the endpoint's own put, not one that arrived
        (see :meth:`place`).

        Anything else, and anything that does not decode, is ignored: positions are the
        simulator's truth, read off the traffic, and bad input is the receiver's to reject.
        """
        try:
            message: Message = codec.decode(payload)
        except ProtocolError:
            return False
        if not isinstance(message, Pose | AgentStatus | Report):
            return False
        return self.place(
            message.agent_id,
            message.x_m,
            message.y_m,
            stamp_s=message.stamp_s,
            authoritative=authoritative,
        )

    def position(self, endpoint: str) -> XY | None:
        """Where ``endpoint`` is (None: never placed)."""
        with self._lock:
            where = self._where.get(endpoint)
        return None if where is None else (where[0], where[1])

    def positions(self) -> dict[str, XY]:
        """A copy of every endpoint's position."""
        with self._lock:
            return {e: (w[0], w[1]) for e, w in self._where.items()}

    def freeze(self) -> None:
        """Judge links from where every endpoint is now, until the next ``freeze``.

        A fleet in one process freezes the board at each iteration's team formation, when
        every vehicle stands where its last drive ended: the links of an iteration are then
        a function of the iteration's positions, not of which vehicle's drive a thread
        happens to be in the middle of when a message leaves (see :meth:`link_positions`).
        """
        with self._lock:
            before = self._frozen or {}
            self._frozen = {e: (w[0], w[1]) for e, w in self._where.items()}
            changed = [e for e, xy in self._frozen.items() if before.get(e) != xy]
            listeners = list(self._listeners)
        for endpoint in changed:
            for listener in listeners:
                listener(endpoint)

    @property
    def frozen(self) -> bool:
        """Whether links are judged from the positions of the last :meth:`freeze`."""
        with self._lock:
            return self._frozen is not None

    def link_positions(self) -> dict[str, XY]:
        """Where links are judged from: the last :meth:`freeze`'s positions (an endpoint
        placed since, and not then, at its current one), else every current position."""
        with self._lock:
            now = {e: (w[0], w[1]) for e, w in self._where.items()}
            return now if self._frozen is None else now | self._frozen

    def note_send(self, key: str, mid: bytes, sender: str) -> None:
        """Remember that ``sender`` put message ``mid`` on ``key`` from where everyone is now.

        A receiver then judges the link as it was when the message left, whatever moved
        while it was in flight (a vehicle puts its map delta, then the pose it ended at).
        """
        with self._lock:
            record = SendRecord(sender, {e: (w[0], w[1]) for e, w in self._where.items()})
            self._sends[(key, mid)] = record
            self._sends.move_to_end((key, mid))
            while len(self._sends) > MAX_SEND_RECORDS:
                self._sends.popitem(last=False)

    def sent(self, key: str, mid: bytes) -> SendRecord | None:
        """The last put of message ``mid`` on ``key`` (None: not put through a wrapped port,
        or forgotten)."""
        with self._lock:
            return self._sends.get((key, mid))

    def add_listener(self, listener: MoveListener) -> None:
        """Call ``listener(endpoint)`` after every change of an endpoint's link position
        (every move, or while frozen each change a :meth:`freeze` makes)."""
        with self._lock:
            self._listeners.append(listener)

    def remove_listener(self, listener: MoveListener) -> None:
        """Stop calling ``listener`` (no error if it was not added)."""
        with self._lock:
            if listener in self._listeners:
                self._listeners.remove(listener)
