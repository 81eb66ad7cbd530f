"""The round state machine of one tracking peer: what arrived, what it sent, when to re-send.

Pure bookkeeping, no bus and no clock of its own (times are passed in): the peer
(``agents.tracking_peer``) offers it every round it receives, tells it every round it sends
and where it is, and asks it which neighbours are still missing and how long to wait before
a stalled round is re-sent. The rules it keeps:

- Rounds are positions ``(step, round_index)``, ordered. A round received for a position
  the peer has passed, or twice from one sender, is a duplicate and is not kept.
- Only the peer's two latest sent rounds are kept for re-sends: a peer is at most one round
  ahead of any neighbour (it cannot finish round k without their round k).
- A stalled neighbour is answered at most once per ``resend_after_s`` per position.
- The first re-send of a stall waits ``max(resend_after_s, resend_round_factor * longest of
  the last rounds)``, at most ``resend_max_s`` (most silences are slow peers, not losses).
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

from protocol.messages import TrackRound

__all__ = ["Position", "RoundBook", "SentRound"]

#: (step, round index).
Position = tuple[int, int]


@dataclass(frozen=True, slots=True)
class SentRound:
    """One of this peer's rounds as put on the bus, with its ``stalled`` twin."""

    position: Position
    plain: bytes
    stalled: bytes


class RoundBook:
    """The rounds one peer holds, has sent and has answered (see the module docstring)."""

    def __init__(
        self,
        *,
        rounds: int,
        resend_after_s: float,
        resend_max_s: float,
        resend_round_factor: float,
    ) -> None:
        self.rounds = rounds
        self.resend_after_s = resend_after_s
        self.resend_max_s = resend_max_s
        self.resend_round_factor = resend_round_factor
        self.position: Position = (-1, -1)
        self._pending: dict[tuple[int, int, str], TrackRound] = {}
        self._sent: list[SentRound] = []
        self._answered: dict[Position, float] = {}
        self._round_s: collections.deque[float] = collections.deque()

    # --- received rounds ------------------------------------------------------------------
    def offer(self, sender: str, msg: TrackRound) -> bool:
        """Keep ``sender``'s round unless it is old or a duplicate; return whether kept."""
        slot = (msg.step, msg.round_index, sender)
        if (msg.step, msg.round_index) < self.position or slot in self._pending:
            return False
        self._pending[slot] = msg
        return True

    def missing(self, position: Position, neighbours: tuple[str, ...]) -> tuple[str, ...]:
        """The neighbours whose round at ``position`` has not arrived."""
        step, k = position
        return tuple(n for n in neighbours if (step, k, n) not in self._pending)

    def take(self, position: Position, sender: str) -> TrackRound:
        """Remove and return ``sender``'s round at ``position`` (it must have arrived)."""
        return self._pending.pop((*position, sender))

    def move_to(self, position: Position) -> int:
        """Go to ``position``; drop older rounds and answers; return the rounds dropped."""
        self.position = position
        for pos in [p for p in self._answered if p < (position[0], position[1] - 1)]:
            del self._answered[pos]
        stale = [s for s in self._pending if (s[0], s[1]) < position]
        for slot in stale:
            del self._pending[slot]  # e.g. a former neighbour's round
        return len(stale)

    # --- sent rounds ----------------------------------------------------------------------
    def sent(self, round_: SentRound) -> None:
        """Remember a round this peer put on the bus (the two latest are kept)."""
        self._sent = [*self._sent[-1:], round_]

    def payload(self, position: Position, *, stalled: bool) -> bytes | None:
        """This peer's round at ``position`` for a re-send (None if no longer held)."""
        for r in self._sent:
            if r.position == position:
                return r.stalled if stalled else r.plain
        return None

    def answer_due(self, position: Position, now: float) -> bool:
        """Whether a stalled neighbour's request for ``position`` should be answered now."""
        return now - self._answered.get(position, -math.inf) >= self.resend_after_s

    def answered(self, position: Position, now: float) -> None:
        """Note that ``position`` was answered at ``now``."""
        self._answered[position] = now

    # --- the stall timer ------------------------------------------------------------------
    def round_took(self, duration_s: float) -> None:
        """Note how long a completed round took (the last ``rounds`` are kept)."""
        self._round_s.append(duration_s)
        while len(self._round_s) > max(self.rounds, 1):
            self._round_s.popleft()

    def first_wait_s(self) -> float:
        """Wait before a stall's first re-send: a multiple of the longest recent round."""
        slowest = max(self._round_s, default=0.0)
        return min(max(self.resend_after_s, self.resend_round_factor * slowest), self.resend_max_s)

    def next_wait_s(self, wait_s: float) -> float:
        """The wait after an unanswered re-send: twice the last one, at most the cap."""
        return min(2.0 * wait_s, self.resend_max_s)
