"""The report wait: at least its timeout, longer while reports keep arriving (fake clock)."""

from __future__ import annotations

from collections.abc import Callable

from coordinator.services.report_wait import await_reports, missing_text


class _Fleet:
    """Reports arriving at given times on a fake clock that a fake pump advances."""

    def __init__(self, arrivals_s: list[float], waiting: int) -> None:
        self.now = 0.0
        self.arrivals_s = sorted(arrivals_s)
        self.waiting = waiting

    def count(self) -> int:
        return sum(t <= self.now for t in self.arrivals_s)

    def done(self) -> bool:
        return self.count() >= self.waiting

    def pump(self, until: Callable[[], bool], timeout_s: float) -> bool:
        deadline = self.now + timeout_s
        while not until():
            if self.now >= deadline:
                return False
            self.now = min(deadline, self.now + 0.01)
        return True

    def wait(self, *, timeout_s: float = 30.0) -> bool:
        return await_reports(
            self.pump, self.done, self.count, lambda: self.now, timeout_s=timeout_s
        )


def test_slow_reports_that_keep_coming_are_all_waited_for() -> None:
    """100 reports about one a second (110 s in all): the wait outlasts its 30 s and ends
    at the last report."""
    fleet = _Fleet([1.1 * (k + 1) for k in range(100)], waiting=100)
    assert fleet.wait() and abs(fleet.now - 110.0) < 0.05


def test_a_lost_agent_costs_the_timeout_when_the_others_report_in_time() -> None:
    """One of 3 never reports; the others do within 2 s: the wait ends at 30 s, as before."""
    fleet = _Fleet([1.0, 2.0], waiting=3)
    assert not fleet.wait() and abs(fleet.now - 30.0) < 0.05


def test_a_lost_agent_costs_at_most_the_gap_after_the_last_report() -> None:
    """One of 100 never reports and the others take 110 s: the wait ends a third of the
    timeout (10 s) after the last report, not 30 s after it."""
    fleet = _Fleet([1.1 * (k + 1) for k in range(99)], waiting=100)
    assert not fleet.wait() and abs(fleet.now - (1.1 * 99 + 10.0)) < 0.05


def test_missing_agents_are_counted_and_listed_in_natural_order_cut_after_ten() -> None:
    """25 ids: the count, the first ten by number (ugv2 before ugv10), then how many more."""
    text = missing_text([f"ugv{k}" for k in range(25, 0, -1)])
    assert (
        text == "25 agents: ugv1, ugv2, ugv3, ugv4, ugv5, ugv6, ugv7, ugv8, ugv9, ugv10 and 15 more"
    )
