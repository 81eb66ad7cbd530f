"""A coordinator standing in for the central one while its team cannot reach the centre.

Issue 11 (Dewan et al. 2013 §IV: teams plan on their own when they are out of touch): in a
deployed fleet, a team cut off from the central coordinator keeps exploring with a coordinator
hosted by one of its UGV processes, the lowest UGV id it can reach
(:mod:`agents.stand_in` elects it and starts the process). That coordinator is an
:class:`~coordinator.services.exploration.ExplorationCoordinator` whose config names the UGV
(``stand_in_for``): its orders and map broadcasts come from that id, its liveliness token is
that id's, and it plans for whichever agents it reaches. Three things set it apart:

- it **hands back**: the moment it sees the central coordinator's token again, or the standby
  token of a lower UGV id (two cut-off teams met again, with the centre still away; the lower
  one's stand-in plans for both), or its host says so (the host agent closed its pipe, or
  ended), its run ends without a word to the agents. The centre (or the lower stand-in) takes
  the agents back with a higher planner epoch, so an order of the stand-in still in flight is
  rejected as stale (docs/teams.md "Planning authority");
- it never ends the run because its host went or handed back: only the centre's "done" ends
  the agents. When its team has nothing reachable left, it waits up to
  ``partition_timeout_s`` for the centre; if the centre is still away then, it ends the run as
  completed (its agents exit with the centre's outcome codes);
- a signal to it ends it as a hand-back (it is a helper process of its host, not the run's).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

from coordinator.services.run_result import Ending
from protocol import keys
from protocol.loop import OwnerLoop, Presence

__all__ = ["StandInRole"]

log = logging.getLogger(__name__)

Pump = Callable[[Callable[[], bool], float], bool]


class StandInRole:
    """When a stand-in coordinator hands its team back.

    Args:
        issuer: the UGV whose process hosts it (its orders' issuer).
        fleet: the fleet.
        host_gone: set when the host agent asks it to end (or ended itself).
    """

    def __init__(
        self, issuer: str, *, fleet: str, host_gone: threading.Event | None = None
    ) -> None:
        self.issuer = keys.check_chunk(issuer, "stand-in id")
        self.fleet = fleet
        self.host_gone = host_gone if host_gone is not None else threading.Event()
        #: The central coordinator's tokens.
        self.central = Presence()
        #: The tokens of the UGVs that can host a stand-in.
        self.standby = Presence()
        #: Why it handed back ('' while it still plans).
        self.reason = ""
        self._stopped: Callable[[], bool] = lambda: False

    @classmethod
    def of(
        cls, stand_in_for: str, fleet: str, host_gone: threading.Event | None
    ) -> StandInRole | None:
        """The role of a coordinator whose config says ``stand_in_for`` (None: the centre)."""
        return cls(stand_in_for, fleet=fleet, host_gone=host_gone) if stand_in_for else None

    def watch(self, loop: OwnerLoop) -> None:
        """Watch the centre's token and the standby tokens, apart from the agents'."""
        loop.watch(
            keys.alive_pattern(self.fleet, "coordinator", keys.COORD_ID), presence=self.central
        )
        loop.watch(keys.alive_pattern(self.fleet, "standby"), presence=self.standby)

    def handed_back(self) -> bool:
        """Whether someone else plans for the team now (the reason is kept in :attr:`reason`)."""
        if self.reason:
            return True
        mine = keys.natural_key(self.issuer)
        lower = [i for i in self.standby.ids() if keys.natural_key(i) < mine]
        if self.central.alive(keys.COORD_ID):
            self.reason = "the central coordinator is back"
        elif lower:
            self.reason = f"{lower[0]} is reachable and stands in for the team"
        elif self.host_gone.is_set():
            self.reason = f"{self.issuer}, its host, ended it"
        if self.reason:
            log.warning("stand-in for %s: handing back: %s", self.issuer, self.reason)
        return bool(self.reason)

    def ending(self) -> Ending:
        """How a stand-in's run that was stopped ended: handed back, or by a signal."""
        if self.handed_back():
            return Ending("stopped", "handed_back", f"handed back: {self.reason}")
        return Ending.signal()

    def stopped(self, stopped: Callable[[], bool]) -> Callable[[], bool]:
        """``stopped`` that is also true once the stand-in handed back (kept for
        :meth:`waited`)."""
        self._stopped = stopped
        return lambda: stopped() or self.handed_back()

    def waited(self, pump: Pump, timeout_s: float) -> bool:
        """Its team has nothing left: wait for the centre; whether it handed back (or was
        stopped) in ``timeout_s`` (False: the centre stayed away, the run is complete)."""
        stopped = self._stopped
        log.info(
            "stand-in for %s: nothing reachable is left for this team; waiting up to %.0f s "
            "for the central coordinator before ending the run",
            self.issuer,
            timeout_s,
        )
        pump(lambda: stopped() or self.handed_back(), timeout_s)
        return stopped() or self.handed_back()
