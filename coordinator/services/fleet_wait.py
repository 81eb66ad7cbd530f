"""Waiting for agents: the fleet's join, their return after a partition, a MAV's return.

DESIGN.md "Bus": a run starts when the expected agents have joined (or fails saying who was
refused); when no agent is live (a router restart cuts everyone off) the coordinator waits
up to ``partition_timeout_s`` for them to return instead of stopping; when nothing reachable
is left while admitted agents are away (a team cut off), it waits as long for them before
ending the run, since their maps may hold what the fused map lacks; and when the floor is
done while the elevated layer is not and every MAV is gone, it waits as long for a MAV.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from coordinator.errors import CoordinatorError
from coordinator.services.admission import Admission, AgentRecord
from coordinator.services.config import CoordinatorConfig
from coordinator.services.map_upkeep import MapUpkeep
from protocol.keys import natural_key
from protocol.loop import Clock, OwnerLoop

__all__ = ["FleetWait"]

log = logging.getLogger(__name__)


class FleetWait:
    """The coordinator's waits for agents, each pumping its loop until a deadline.

    Args:
        config: the run's timeouts and expected fleet size.
        loop: the coordinator's owner loop.
        admission: who is admitted and present.
        maps: fetches the joining agents' maps.
        live: the present, ready agents, sorted by id.
        clock: the coordinator's clock.
    """

    def __init__(
        self,
        *,
        config: CoordinatorConfig,
        loop: OwnerLoop,
        admission: Admission,
        maps: MapUpkeep,
        live: Callable[[], list[AgentRecord]],
        clock: Clock,
    ) -> None:
        self.config = config
        self.loop = loop
        self.admission = admission
        self.maps = maps
        self.live = live
        self.clock = clock

    def join(self, stopped: Callable[[], bool], iteration: int) -> int:
        """Wait for the expected agents and their maps; the iteration to run next.

        That is ``iteration``, or the one after the last the agents executed under an
        earlier coordinator (this one is a restart).

        Raises:
            CoordinatorError: the expected agents did not join in time, or were refused.
        """
        expected = self.config.expected_agents
        log.info(
            "waiting up to %.0f s for %d agent(s) to join", self.config.join_timeout_s, expected
        )
        joined = self.loop.pump(
            lambda: (
                len(self.live()) >= expected
                or self.admission.hopeless(len(self.live()), expected)
                or stopped()
            ),
            self.config.join_timeout_s,
        )
        if stopped():
            return iteration
        refusals = self.admission.refusals()
        if refusals and len(self.live()) < expected:
            raise CoordinatorError(
                f"only {len(self.live())} of {expected} agents joined; refused: "
                + "; ".join(r.detail for r in refusals)
            )
        if not joined:
            raise CoordinatorError(
                f"only {len(self.live())} of {expected} agents joined within "
                f"{self.config.join_timeout_s} s"
            )
        live = self.live()
        self.maps.await_maps(
            {r.agent_id: (r.epoch, max(r.last_map_seq, 0)) for r in live}, joining=True
        )
        last = max(r.last_iteration for r in live)
        if last >= iteration:
            log.warning(
                "the agents executed up to iteration %d under an earlier coordinator: "
                "continuing the run after it, on the map rebuilt from their snapshots",
                last,
            )
            return last + 1
        return iteration

    def workable(self) -> list[AgentRecord]:
        """The live agents, or none when only MAVs are left: a MAV follows a UGV and flies
        only where a UGV sees it (Dewan et al. 2013 §III-C), so without a UGV nothing moves."""
        robots = self.live()
        return robots if any(r.kind != "mav" for r in robots) else []

    def await_return(self, stopped: Callable[[], bool]) -> list[AgentRecord]:
        """No live agent (or no UGV): wait up to ``partition_timeout_s`` for one to come back."""
        timeout = self.config.partition_timeout_s
        what = "agent" if not self.live() else "UGV (MAVs cannot work alone)"
        log.warning("no live %s: waiting up to %.0f s for agents to come back", what, timeout)
        started = self.clock()
        self.loop.pump(lambda: bool(self.workable()) or stopped(), timeout)
        robots = self.workable()
        if robots:
            log.warning(
                "%s back after %.1f s: resuming",
                ", ".join(r.agent_id for r in robots),
                self.clock() - started,
            )
        elif not stopped():
            log.warning("no agent came back within %.0f s: stopping", timeout)
        return robots

    def absent(self) -> list[str]:
        """Admitted agents that are gone or not ready now (cut off, hung, killed)."""
        live = {r.agent_id for r in self.live()}
        away = [a for a, r in self.admission.records.items() if r.epoch >= 0 and a not in live]
        return sorted(away, key=natural_key)

    def await_absent(self, stopped: Callable[[], bool]) -> bool:
        """Nothing reachable is left, but admitted agents are away: wait up to
        ``partition_timeout_s`` for one of them to come back, since a cut-off agent's map may
        hold cells (and frontiers) the fused map lacks; whether one did."""
        away = self.absent()
        if not away:
            return False
        timeout = self.config.partition_timeout_s
        log.warning(
            "nothing reachable is left, but %s %s away: waiting up to %.0f s for them before "
            "ending the run",
            ", ".join(away),
            "is" if len(away) == 1 else "are",
            timeout,
        )

        def back() -> list[str]:
            return [r.agent_id for r in self.live() if r.agent_id in away]

        if self.loop.pump(lambda: bool(back()) or stopped(), timeout) and back():
            log.warning("%s back: planning again", ", ".join(back()))
            return True
        if not stopped():
            log.warning("none came back within %.0f s: ending the run", timeout)
        return False

    def mavs_gone(self) -> bool:
        """Whether MAVs were admitted and every one of them is gone (or not ready)."""
        records = [r for r in self.admission.records.values() if r.kind == "mav" and r.epoch >= 0]
        return bool(records) and not any(
            self.admission.alive(r.agent_id) and r.ready for r in records
        )

    def await_mav(self, stopped: Callable[[], bool]) -> bool:
        """Wait up to ``partition_timeout_s`` for a MAV to come back; whether one did."""
        timeout = self.config.partition_timeout_s
        log.warning(
            "the floor is done but the elevated layer is not, and no MAV is here: waiting up "
            "to %.0f s for one to come back",
            timeout,
        )

        def back() -> bool:
            return any(r.kind == "mav" for r in self.live())

        if self.loop.pump(lambda: back() or stopped(), timeout) and back():
            log.warning("a MAV is back: resuming")
            return True
        if not stopped():
            log.warning("no MAV came back within %.0f s: ending the run, not completed", timeout)
        return False
