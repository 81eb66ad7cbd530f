"""Who is in which team, and which planner each team takes orders from."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from typing import ClassVar, Final

import numpy as np
import numpy.typing as npt

from protocol.errors import FieldError, OversizedError
from protocol.messages._checks import check_id, same_fields, sorted_ids

#: Most agents one membership message names.
MAX_TEAM_AGENTS: Final = 4096


def _no_ids() -> npt.NDArray[np.uint32]:
    return np.zeros(0, dtype=np.uint32)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class TeamMembership:
    """The teams of one iteration, published by the coordinator on ``coord/teams``.

    Team ``team_ids[t]`` is led by ``leaders[t]`` (the member that hosts its planner, the
    lowest UGV id) and takes orders from ``issuers[t]``: that leader, or
    :data:`protocol.keys.COORD_ID` while the central planner plans for the team (teams off,
    or the whole fleet in one team). Agent ``agents[i]`` is in team ``team_of[i]``.
    ``epoch`` is the planner epoch the iteration's assignments carry (see
    :class:`~protocol.messages.Assignment`).
    """

    iteration: int
    epoch: int
    team_ids: npt.NDArray[np.uint32] = field(default_factory=_no_ids)
    leaders: tuple[str, ...] = ()
    issuers: tuple[str, ...] = ()
    agents: tuple[str, ...] = ()
    team_of: npt.NDArray[np.uint32] = field(default_factory=_no_ids)

    ARRAY_DTYPES: ClassVar[dict[str, str]] = {"team_ids": "<u4", "team_of": "<u4"}

    def __post_init__(self) -> None:
        if self.iteration < 0 or self.epoch < 0:
            raise FieldError(
                f"iteration and epoch must be >= 0, got {self.iteration}, {self.epoch}"
            )
        sorted_ids("team_ids", self.team_ids)
        n_teams = self.team_ids.size
        if len(self.leaders) != n_teams or len(self.issuers) != n_teams:
            raise FieldError(
                f"leaders and issuers need one id per team ({n_teams}), got "
                f"{len(self.leaders)} and {len(self.issuers)}"
            )
        if len(self.agents) > MAX_TEAM_AGENTS:
            raise OversizedError(f"a membership names at most {MAX_TEAM_AGENTS} agents")
        if self.team_of.dtype != np.uint32 or self.team_of.shape != (len(self.agents),):
            raise FieldError(f"team_of must be a 1-D uint32 array of {len(self.agents)} team ids")
        for agent in self.agents:
            check_id(agent, "agents[]")
        if len(set(self.agents)) != len(self.agents):
            raise FieldError("agents must name each agent once")
        if not bool(np.isin(self.team_of, self.team_ids).all()):
            raise FieldError("every team_of entry must be one of team_ids")
        for t, (leader, issuer) in enumerate(zip(self.leaders, self.issuers, strict=True)):
            check_id(issuer, "issuers[]")
            if self.team_of_agent(leader) != int(self.team_ids[t]):
                raise FieldError(
                    f"leader {leader!r} of team {int(self.team_ids[t])} must be one of its agents"
                )

    def team_of_agent(self, agent_id: str) -> int | None:
        """The team ``agent_id`` is in (None: in none)."""
        try:
            return int(self.team_of[self.agents.index(agent_id)])
        except ValueError:
            return None

    def members(self, team_id: int) -> tuple[str, ...]:
        """The agents of team ``team_id``, in the message's order."""
        return tuple(a for a, t in zip(self.agents, self.team_of, strict=True) if t == team_id)

    def leader(self, team_id: int) -> str:
        """The leader of team ``team_id`` (KeyError: no such team)."""
        return self.leaders[self._index(team_id)]

    def issuer(self, team_id: int) -> str:
        """The planner team ``team_id`` takes orders from (KeyError: no such team)."""
        return self.issuers[self._index(team_id)]

    def _index(self, team_id: int) -> int:
        at = int(np.searchsorted(self.team_ids, team_id))
        if at == self.team_ids.size or int(self.team_ids[at]) != team_id:
            raise KeyError(team_id)
        return at

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TeamMembership):
            return NotImplemented
        return same_fields(
            self,
            other,
            ("iteration", "epoch", "leaders", "issuers", "agents"),
            ("team_ids", "team_of"),
        )

    __hash__ = None  # type: ignore[assignment]  # holds arrays: not hashable


#: Longest planning configuration a :class:`PlannerSettings` carries (TOML text, bytes).
MAX_SETTINGS_BYTES: Final = 16 * 1024


@dataclass(frozen=True, slots=True, kw_only=True)
class PlannerSettings:
    """How a coordinator plans, for the UGVs that may stand in for it (issue 11).

    The central coordinator answers queries on ``coord/settings`` with its own: the
    allocator's name and its planning configuration as the TOML text of a
    ``tandem-coordinator --config`` file (the iteration limit and timeouts, ``[exploration]``,
    ``[team]``, ``[teams]``). A UGV that hosts a stand-in starts it with them, so a team cut
    off from the centre plans as the centre did. ``issuer`` is the coordinator that answered
    (:data:`protocol.keys.COORD_ID` for the centre; a stand-in answers with its host's id).
    """

    issuer: str
    allocator: str
    config_toml: str

    def __post_init__(self) -> None:
        check_id(self.issuer, "issuer")
        check_id(self.allocator, "allocator")
        size = len(self.config_toml.encode("utf-8"))
        if size > MAX_SETTINGS_BYTES:
            raise OversizedError(f"config_toml holds {size} bytes, more than {MAX_SETTINGS_BYTES}")
        try:
            tomllib.loads(self.config_toml)
        except tomllib.TOMLDecodeError as exc:
            raise FieldError(f"config_toml is not valid TOML: {exc}") from exc
