"""How long an iteration waits for its reports: a deadline that moves while reports arrive.

A fixed wait does not fit every fleet: 100 UGVs in one loaded process took ~110 s to report
one iteration, so a fixed 30 s ran out while the reports were still coming in, and half the
fleet drove 0 m. The wait here is at least ``timeout_s`` after the orders went out and, past
that, lasts as long as reports keep coming: it ends ``gap_s`` after the latest one. A truly
lost agent (present, but never reporting) costs ``timeout_s`` when the others report in
time, as with a fixed wait, and at most ``gap_s`` (<= ``timeout_s``) past the last report of
the others when they are slow.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable
from typing import Final

from coordinator.errors import CoordinatorError
from coordinator.services.team import natural_key

__all__ = ["GAP_FRACTION", "MAX_LISTED", "await_reports", "missing_text"]

#: ``gap_s`` of a wait, as a fraction of its ``timeout_s``.
GAP_FRACTION: Final = 1 / 3
#: Most agent ids a warning lists (then "and N more").
MAX_LISTED: Final = 10


def await_reports(
    pump: Callable[[Callable[[], bool], float], bool],
    done: Callable[[], bool],
    count: Callable[[], int],
    clock: Callable[[], float],
    *,
    timeout_s: float,
    gap_s: float | None = None,
) -> bool:
    """Pump until ``done()``: at least ``timeout_s``, then while reports keep arriving.

    Args:
        pump: handles messages until its condition holds or its timeout passes (the owner
            loop's :meth:`~protocol.loop.OwnerLoop.pump`); returns whether it held.
        done: whether every report waited for is in (or its agent gone).
        count: how many reports have arrived so far (progress).
        clock: the owner loop's clock.
        timeout_s: the least wait after the orders went out.
        gap_s: the most time between two reports once ``timeout_s`` has passed (default:
            ``GAP_FRACTION`` of ``timeout_s``).

    Returns:
        Whether ``done()`` held in the end.
    """
    gap = timeout_s * GAP_FRACTION if gap_s is None else gap_s
    if not (timeout_s > 0 and 0 < gap <= timeout_s):
        raise CoordinatorError(f"need 0 < gap_s <= timeout_s, got {gap} and {timeout_s}")
    start = clock()
    seen, last_at = count(), start
    while True:
        left = max(start + timeout_s, last_at + gap) - clock()
        if left <= 0:
            return done()
        if pump(functools.partial(_done_or_more, done, count, seen), left) and done():
            return True
        now, before, seen = clock(), seen, count()
        if seen != before:
            last_at = now


def _done_or_more(done: Callable[[], bool], count: Callable[[], int], seen: int) -> bool:
    return done() or count() != seen


def missing_text(agents: Iterable[str], limit: int = MAX_LISTED) -> str:
    """``3 agents: ugv2, ugv10, ugv11`` in natural order, cut after ``limit`` ids."""
    ids = sorted(set(agents), key=natural_key)
    shown = ", ".join(ids[:limit])
    more = f" and {len(ids) - limit} more" if len(ids) > limit else ""
    noun = "agent" if len(ids) == 1 else "agents"
    return f"{len(ids)} {noun}: {shown}{more}"
