"""Replaying a recording: its raw bus messages republished on their keys, in order.

Messages go out in receive-time order, paced by the recorded gaps divided by ``speed``
(``inf``: no waiting), each with the QoS its original publisher used, except that poses are
sent reliably (a live pose may be dropped under congestion, latest wins; a replay that is
asked for every message delivers every one, however fast it runs). ``fleet`` moves them
onto another fleet's keys, so a replay does not mix with a live fleet of the same name. A
put made before Zenoh knows a remote subscriber is dropped, so every key's publisher is
declared first and the replay waits (up to ``wait_s``) until a subscriber matches one of
them: a consumer declares its subscriptions together (a coordinator: maps, statuses and
reports), so once one matches the others do, while keys nobody subscribes to (poses, for a
coordinator) would never match.

To re-run a coordinator on a recorded mission, replay with ``agents_only`` (the recorded
coordinator's own messages stay out) and :class:`~recording.stand_in.StandIns` on the same
session: they hold the recorded agents' liveliness tokens and answer their resync queries,
so a fresh coordinator admits the replayed agents and fuses every delta they sent.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from protocol.keys import ROOT, check_chunk
from protocol.polling import wait_until
from protocol.port import QosClass
from recording.errors import RecordingError
from recording.reader import BusMessage, Recording
from recording.stand_in import StandIns, is_agent_key
from recording.topics import qos_of_key, replay_key

#: How often a replay that stands in for agents looks for queries while it waits.
_ANSWER_PERIOD_S = 0.01

__all__ = ["ReplayBus", "ReplayPublisher", "ReplayResult", "check_speed", "replay", "retarget"]


class ReplayPublisher(Protocol):
    """A declared publisher that can say whether a remote subscriber matches it."""

    def put(self, payload: bytes) -> None:
        """Publish one payload."""

    def matched(self) -> bool:
        """Whether at least one remote subscriber is known."""


class ReplayBus(Protocol):
    """The part of :class:`protocol.bus.Bus` a replay uses."""

    def publisher(self, key: str, qos: QosClass) -> ReplayPublisher:
        """Declare (once per key) a publisher with the QoS of ``qos``."""


@dataclass(frozen=True, slots=True, kw_only=True)
class ReplayResult:
    """What a replay did: messages published, keys used, wall time, and whether it stopped."""

    published: int
    keys: int
    wall_time_s: float
    stopped: bool
    matched: bool


def check_speed(speed: float) -> float:
    """``speed`` if it is > 0 (``inf`` allowed), else RecordingError."""
    if math.isnan(speed) or speed <= 0:
        raise RecordingError(f"speed must be > 0 (inf: as fast as possible), got {speed}")
    return speed


def retarget(key: str, fleet: str | None) -> str:
    """The key to publish a recorded key on: its map key for a resync, another fleet's."""
    out = replay_key(key)
    if fleet is None:
        return out
    parts = out.split("/")
    if len(parts) < 3 or parts[0] != ROOT:
        raise RecordingError(f"recorded key {key!r} is not a tandem key")
    parts[1] = check_chunk(fleet, "fleet")
    return "/".join(parts)


def replay(
    bus: ReplayBus,
    recording: Recording,
    *,
    speed: float = 1.0,
    fleet: str | None = None,
    wait_s: float = 2.0,
    stop: threading.Event | None = None,
    clock: Callable[[], float] = time.monotonic,
    agents_only: bool = False,
    stand_ins: StandIns | None = None,
    linger_s: float = 0.0,
) -> ReplayResult:
    """Publish ``recording``'s bus messages on ``bus``.

    ``agents_only`` publishes the agents' streams alone (``tandem/<fleet>/agent/...``).
    ``stand_ins`` are told every put and answer their queries between puts and waits, and
    for ``linger_s`` after the last put.

    Raises:
        RecordingError: a bad speed or fleet, or a recorded key that is not tandem's.
        BusError: the session refused a put (it closed).
    """
    check_speed(speed)
    stop = stop if stop is not None else threading.Event()
    plan: list[tuple[BusMessage, str, ReplayPublisher]] = []
    publishers: dict[str, ReplayPublisher] = {}
    for message in recording.messages:
        key = retarget(message.key, fleet)
        if agents_only and not is_agent_key(key):
            continue
        publisher = publishers.get(key)
        if publisher is None:
            qos = qos_of_key(key)
            publisher = bus.publisher(key, "bulk" if qos == "pose" else qos)
            publishers[key] = publisher
        plan.append((message, key, publisher))

    def someone_listens() -> bool:
        if stand_ins is not None:
            stand_ins.answer()
        return stop.is_set() or any(p.matched() for p in publishers.values())

    matched = wait_until(someone_listens, wait_s)
    started = clock()
    published = 0
    first_ns = plan[0][0].log_time_ns if plan else 0
    for message, key, publisher in plan:
        if math.isfinite(speed):
            due = started + (message.log_time_ns - first_ns) / 1e9 / speed
            if _wait(due - clock(), stop, stand_ins):
                break
        if stop.is_set():
            break
        publisher.put(message.payload)
        published += 1
        if stand_ins is not None:
            stand_ins.sent(key, message.payload)
            stand_ins.answer()
    if stand_ins is not None and not stop.is_set():
        _wait(linger_s, stop, stand_ins)
    return ReplayResult(
        published=published,
        keys=len(publishers),
        wall_time_s=clock() - started,
        stopped=published < len(plan),
        matched=matched and not stop.is_set(),
    )


def _wait(delay_s: float, stop: threading.Event, stand_ins: StandIns | None) -> bool:
    """Wait ``delay_s`` (answering the stand-ins' queries meanwhile); whether ``stop`` is set."""
    if delay_s <= 0:
        return stop.is_set()
    if stand_ins is None:
        return stop.wait(delay_s)
    end = time.monotonic() + delay_s
    while (left := end - time.monotonic()) > 0:
        if stop.wait(min(left, _ANSWER_PERIOD_S)):
            return True
        stand_ins.answer()
    return stop.is_set()
