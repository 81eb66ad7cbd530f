"""Key expressions of the tandem bus (DESIGN.md "Keys").

Layout, one chunk per id so single-chunk wildcards (``*``) select a set of agents::

    tandem/<fleet>/agent/<id>/<stream>          stream in STREAMS
    tandem/<fleet>/agent/<id>/route             inspection: the route the agent is to follow
    tandem/<fleet>/agent/<id>/inspection-report inspection: what the agent did with it
    tandem/<fleet>/agent/<id>/map/resync        queryable: an agent's full own map
    tandem/<fleet>/coord/<topic>                coordinator topics (map, status, ...)
    tandem/<fleet>/coord/status                 run state and refusals; a queryable too
    tandem/<fleet>/coord/teams                  team membership (TeamMembership)
    tandem/<fleet>/alive/<role>/<id>/<zid>      liveliness tokens
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Final, Literal

from protocol.errors import KeyExprError

ROOT: Final = "tandem"
STREAMS: Final = (
    "pose",
    "map",
    "status",
    "assign",
    "report",
    "track",
    "route",
    "inspection-report",
)
#: ``standby``: a UGV process that can host the coordinator role for its team when the central
#: coordinator is out of reach (docs/teams.md "Standing in for the centre").
ROLES: Final = ("agent", "coordinator", "router", "standby")
#: The id a coordinator uses for its liveliness token and its map broadcasts, and the
#: issuer of the assignments the central planner makes.
COORD_ID: Final = "coord"
#: The coordinator topic that team membership is published on.
TEAMS_TOPIC: Final = "teams"
#: The coordinator's topic for how it plans (a stand-in's allocator and config, issue 11).
SETTINGS_TOPIC: Final = "settings"
Stream = Literal["pose", "map", "status", "assign", "report", "track", "route", "inspection-report"]
Role = Literal["agent", "coordinator", "router", "standby"]

CHUNK_PATTERN: Final = re.compile(r"[A-Za-z0-9_\-]{1,64}")


def check_chunk(value: str, what: str) -> str:
    """Return ``value`` if it is a legal single key chunk, else raise KeyExprError."""
    if not isinstance(value, str) or not CHUNK_PATTERN.fullmatch(value):
        raise KeyExprError(
            f"{what} must be 1-64 characters of letters, digits, '_' or '-', got {value!r}"
        )
    return value


def agent_key(fleet: str, agent_id: str, stream: Stream) -> str:
    """Key of one agent's stream, e.g. ``tandem/f/agent/ugv1/pose``."""
    if stream not in STREAMS:
        raise KeyExprError(f"stream must be one of {STREAMS}, got {stream!r}")
    return (
        f"{ROOT}/{check_chunk(fleet, 'fleet')}/agent/{check_chunk(agent_id, 'agent id')}/{stream}"
    )


def all_agents_key(fleet: str, stream: Stream) -> str:
    """Key expression matching one stream of every agent of a fleet."""
    if stream not in STREAMS:
        raise KeyExprError(f"stream must be one of {STREAMS}, got {stream!r}")
    return f"{ROOT}/{check_chunk(fleet, 'fleet')}/agent/*/{stream}"


def agent_resync_key(fleet: str, agent_id: str) -> str:
    """Queryable key answering with an agent's whole own map."""
    return f"{agent_key(fleet, agent_id, 'map')}/resync"


def coord_key(fleet: str, topic: str) -> str:
    """Key of a coordinator topic, e.g. ``tandem/f/coord/map``; ``topic`` may hold '/'."""
    parts = topic.split("/")
    for part in parts:
        check_chunk(part, "coordinator topic chunk")
    return f"{ROOT}/{check_chunk(fleet, 'fleet')}/coord/{topic}"


def alive_key(fleet: str, role: Role, ident: str, zid: str) -> str:
    """Liveliness token key of one process."""
    if role not in ROLES:
        raise KeyExprError(f"role must be one of {ROLES}, got {role!r}")
    return (
        f"{ROOT}/{check_chunk(fleet, 'fleet')}/alive/{role}/"
        f"{check_chunk(ident, 'id')}/{check_chunk(zid, 'session zid')}"
    )


def alive_pattern(fleet: str, role: Role | None = None, ident: str | None = None) -> str:
    """Liveliness key expression matching every token of a role (or of any role), or only
    the tokens of one id in it."""
    chunk = "*" if role is None else role
    who = "*" if ident is None else check_chunk(ident, "id")
    return f"{ROOT}/{check_chunk(fleet, 'fleet')}/alive/{chunk}/{who}/*"


def natural_key(ident: str) -> tuple[object, ...]:
    """Sort key that orders digits by value: ``mav2`` before ``mav10`` (ties such as ``ugv01``
    and ``ugv1`` go by the text, so every process orders the same ids the same way)."""
    return (*(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", ident)), ident)


@dataclass(frozen=True, slots=True, kw_only=True)
class AgentKey:
    """A parsed agent stream key."""

    fleet: str
    agent_id: str
    stream: Stream


@dataclass(frozen=True, slots=True, kw_only=True)
class AliveKey:
    """A parsed liveliness token key."""

    fleet: str
    role: Role
    ident: str
    zid: str


def parse_agent_key(key: str) -> AgentKey:
    """Parse ``tandem/<fleet>/agent/<id>/<stream>``; raise KeyExprError otherwise."""
    parts = str(key).split("/")
    if len(parts) != 5 or parts[0] != ROOT or parts[2] != "agent" or parts[4] not in STREAMS:
        raise KeyExprError(f"not an agent stream key: {key!r}")
    stream: Stream = parts[4]  # type: ignore[assignment]  # checked against STREAMS above
    return AgentKey(
        fleet=check_chunk(parts[1], "fleet"),
        agent_id=check_chunk(parts[3], "agent id"),
        stream=stream,
    )


def parse_alive_key(key: str) -> AliveKey:
    """Parse ``tandem/<fleet>/alive/<role>/<id>/<zid>``; raise KeyExprError otherwise."""
    parts = str(key).split("/")
    if len(parts) != 6 or parts[0] != ROOT or parts[2] != "alive" or parts[3] not in ROLES:
        raise KeyExprError(f"not a liveliness key: {key!r}")
    role: Role = parts[3]  # type: ignore[assignment]  # checked against ROLES above
    return AliveKey(
        fleet=check_chunk(parts[1], "fleet"),
        role=role,
        ident=check_chunk(parts[4], "id"),
        zid=check_chunk(parts[5], "session zid"),
    )
