"""Which planner an agent takes orders from, and which team it is in (issue 11).

Every :class:`~protocol.messages.Assignment` names its planning authority: ``issuer`` (the
central coordinator, :data:`protocol.keys.COORD_ID`, or the team leader hosting the planner)
and ``epoch``, a planner epoch raised whenever the authority over the agent changes
(hand-over to a leader, hand-back to the centre, a restarted coordinator: docs/teams.md,
"Planning authority"). The agent keeps the highest (epoch, issuer) it has accepted:

- an order of a higher epoch is taken, and its issuer becomes the authority;
- an order of the same epoch and issuer is taken;
- an order of an older epoch is rejected with :class:`~protocol.errors.StaleEpochError`;
- an order of the same epoch from another issuer is rejected with
  :class:`~protocol.errors.ConflictingIssuerError`.

This is what RACER's stale-ownership bug lacked: a leader that lost its team (the centre is
back) may still have orders in flight, and one arriving late must not send the vehicle off
again. The errors are raised in the agent's assign handler, so the owner loop counts them by
kind and logs the first of each kind (STYLE.md "Errors"); the agent keeps the order of the
current authority it already has.

The coordinator's :class:`~protocol.messages.TeamMembership` (``coord/teams``) tells the agent
its team, its leader and the planner the team takes orders from in a planner epoch: a newer
one raises the authority before the first order of that epoch arrives, so a hand-back
announced there already retires the old leader.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from protocol import codec
from protocol.errors import ConflictingIssuerError, StaleEpochError
from protocol.messages import Assignment, TeamMembership

__all__ = ["PlanningAuthority", "TeamInfo"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True, kw_only=True)
class TeamInfo:
    """The agent's team as the last membership told it."""

    team_id: int
    leader: str
    issuer: str
    members: tuple[str, ...]
    epoch: int
    iteration: int


class PlanningAuthority:
    """The highest (planner epoch, issuer) one agent has accepted, and its team.

    Args:
        agent_id: the agent it judges orders for.
    """

    def __init__(self, agent_id: str) -> None:
        self.agent_id = agent_id
        #: The accepted planner epoch (-1: none yet) and its issuer ('' then).
        self.epoch = -1
        self.issuer = ""
        #: The agent's team from the newest membership naming it (None: none yet).
        self.team: TeamInfo | None = None

    @property
    def team_id(self) -> int:
        """The agent's team id (-1: no membership has named it yet)."""
        return -1 if self.team is None else self.team.team_id

    def admit(self, assignment: Assignment) -> None:
        """Take ``assignment``'s authority, or raise if it has none over this agent any more.

        Raises:
            StaleEpochError: the order is of an older planner epoch than the accepted one.
            ConflictingIssuerError: the order is of the accepted epoch, from another issuer.
        """
        self._raise_to(assignment.epoch, assignment.issuer, f"order {assignment.iteration}")

    def take_membership(self, membership: TeamMembership) -> None:
        """Record this agent's team from ``membership`` and raise the authority to it.

        A membership of an epoch older than the accepted one or older (epoch, iteration)
        than the one recorded, or not naming this agent, changes nothing.

        Raises:
            ConflictingIssuerError: it names another issuer for this agent's team in the
                accepted epoch.
        """
        team_id = membership.team_of_agent(self.agent_id)
        if team_id is None or membership.epoch < self.epoch:
            return  # not about this agent, or of an authority already superseded
        known = self.team
        if known is not None and (membership.epoch, membership.iteration) < (
            known.epoch,
            known.iteration,
        ):
            return  # overtaken by a newer membership
        issuer = membership.issuer(team_id)
        self._raise_to(membership.epoch, issuer, f"membership {membership.iteration}")
        team = TeamInfo(
            team_id=team_id,
            leader=membership.leader(team_id),
            issuer=issuer,
            members=membership.members(team_id),
            epoch=membership.epoch,
            iteration=membership.iteration,
        )
        if known is None or (known.team_id, known.leader, known.issuer) != (
            team.team_id,
            team.leader,
            team.issuer,
        ):
            log.info(
                "%s: in team %d (leader %s, orders from %s, planner epoch %d)",
                self.agent_id,
                team.team_id,
                team.leader,
                team.issuer,
                team.epoch,
            )
        self.team = team

    def take_membership_payload(self, key: str, payload: bytes) -> None:
        """An owner-loop handler for the membership key (decode errors reach the loop)."""
        self.take_membership(codec.decode(payload, TeamMembership))

    def _raise_to(self, epoch: int, issuer: str, what: str) -> None:
        if epoch < self.epoch:
            raise StaleEpochError(
                f"{self.agent_id}: {what} from {issuer!r} is of planner epoch {epoch}, older "
                f"than the accepted {self.epoch} of {self.issuer!r}: ignored"
            )
        if epoch == self.epoch and issuer != self.issuer:
            raise ConflictingIssuerError(
                f"{self.agent_id}: {what} from {issuer!r} is of planner epoch {epoch}, whose "
                f"authority is {self.issuer!r}: ignored"
            )
        if epoch > self.epoch:
            if self.epoch >= 0:
                log.info(
                    "%s: planning authority %s (epoch %d) -> %s (epoch %d)",
                    self.agent_id,
                    self.issuer,
                    self.epoch,
                    issuer,
                    epoch,
                )
            self.epoch, self.issuer = epoch, issuer
