"""The planning authority on the wire: Assignment issuer/epoch, status fields, TeamMembership."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol import codec
from protocol.errors import FieldError, OversizedError
from protocol.messages import MAX_TEAM_AGENTS, AgentStatus, Assignment, TeamMembership

ids = st.from_regex(r"[A-Za-z0-9_\-]{1,12}", fullmatch=True)
epochs = st.integers(0, 2**62)


@given(issuer=ids, epoch=epochs, iteration=st.integers(0, 2**31))
def test_assignment_authority_round_trip(issuer: str, epoch: int, iteration: int) -> None:
    """Any valid issuer and planner epoch survive encoding."""
    order = Assignment(
        iteration=iteration, agent_id="u1", has_goal=False, issuer=issuer, epoch=epoch
    )
    back = codec.decode(codec.encode(order), Assignment)
    assert back == order and (back.issuer, back.epoch) == (issuer, epoch)


@pytest.mark.parametrize(
    ("fields", "match"),
    [({"issuer": ""}, "issuer"), ({"issuer": "a/b"}, "issuer"), ({"epoch": -1}, "epoch")],
)
def test_assignment_with_a_bad_authority(fields: dict[str, object], match: str) -> None:
    """An empty or multi-chunk issuer, or a negative planner epoch, is refused."""
    kwargs: dict[str, object] = {"issuer": "coord", "epoch": 0, **fields}
    with pytest.raises(FieldError, match=match):
        Assignment(iteration=0, agent_id="u1", has_goal=False, **kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize("missing", ["issuer", "epoch"])
def test_assignment_without_its_authority_is_refused_on_the_wire(missing: str) -> None:
    """A schema-3 assignment lacking issuer or epoch does not decode: both are required."""
    body = {"iteration": 0, "agent_id": "u1", "has_goal": False, "issuer": "coord", "epoch": 0}
    del body[missing]
    payload = msgpack.packb([codec.SCHEMA_VERSION, "Assignment", body])
    with pytest.raises(FieldError, match=f"Assignment.{missing} is missing"):
        codec.decode(payload, Assignment)


def test_status_authority_fields_round_trip() -> None:
    """A status's planner epoch, issuer and team survive encoding."""
    status = AgentStatus(
        agent_id="u1",
        kind="ugv",
        state="ready",
        epoch=1,
        stamp_s=0.0,
        x_m=0.0,
        y_m=0.0,
        planner_epoch=4,
        planner_issuer="ugv2",
        team=3,
    )
    assert codec.decode(codec.encode(status), AgentStatus) == status


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"planner_epoch": 2}, "both set or neither"),
        ({"planner_issuer": "coord"}, "both set or neither"),
        ({"planner_epoch": -2}, ">= -1"),
        ({"team": -2}, ">= -1"),
    ],
)
def test_status_with_a_bad_authority(fields: dict[str, object], match: str) -> None:
    """A planner epoch without its issuer (or the reverse), or a team below -1, is refused."""
    with pytest.raises(FieldError, match=match):
        AgentStatus(
            agent_id="u1",
            kind="ugv",
            state="ready",
            epoch=1,
            stamp_s=0.0,
            x_m=0.0,
            y_m=0.0,
            **fields,  # type: ignore[arg-type]
        )


@st.composite
def memberships(draw: st.DrawFn) -> TeamMembership:
    agents = draw(st.lists(ids, min_size=1, max_size=20, unique=True))
    team_ids = sorted(draw(st.sets(st.integers(0, 1000), min_size=1, max_size=len(agents))))
    # Every team gets at least one member: the first len(team_ids) agents lead them.
    team_of = team_ids + draw(
        st.lists(
            st.sampled_from(team_ids),
            min_size=len(agents) - len(team_ids),
            max_size=len(agents) - len(team_ids),
        )
    )
    leaders = tuple(agents[: len(team_ids)])
    issuers = tuple(draw(st.sampled_from(["coord", leader])) for leader in leaders)
    return TeamMembership(
        iteration=draw(st.integers(0, 2**31)),
        epoch=draw(epochs),
        team_ids=np.array(team_ids, dtype=np.uint32),
        leaders=leaders,
        issuers=issuers,
        agents=tuple(agents),
        team_of=np.array(team_of, dtype=np.uint32),
    )


@given(membership=memberships())
def test_membership_round_trip(membership: TeamMembership) -> None:
    """Any valid membership decodes to an equal one, every agent in its team."""
    back = codec.decode(codec.encode(membership), TeamMembership)
    assert back == membership
    for agent, team in zip(membership.agents, membership.team_of, strict=True):
        assert back.team_of_agent(agent) == int(team)
        assert agent in back.members(int(team))


def _membership(**fields: object) -> TeamMembership:
    base: dict[str, object] = {
        "iteration": 0,
        "epoch": 1,
        "team_ids": np.array([0, 2], dtype=np.uint32),
        "leaders": ("ugv1", "ugv2"),
        "issuers": ("ugv1", "ugv2"),
        "agents": ("ugv1", "mav1", "ugv2"),
        "team_of": np.array([0, 0, 2], dtype=np.uint32),
    }
    return TeamMembership(**{**base, **fields})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"leaders": ("ugv1",)}, "one id per team"),
        ({"issuers": ("ugv1", "ugv2", "coord")}, "one id per team"),
        ({"leaders": ("ugv2", "ugv1")}, "must be one of its agents"),
        ({"team_of": np.array([0, 1, 2], dtype=np.uint32)}, "one of team_ids"),
        ({"team_of": np.array([0, 2], dtype=np.uint32)}, "1-D uint32 array of 3"),
        ({"agents": ("ugv1", "ugv1", "ugv2")}, "each agent once"),
        ({"team_ids": np.array([2, 0], dtype=np.uint32)}, "strictly increasing"),
        ({"issuers": ("ugv1", "")}, "issuers"),
        ({"epoch": -1}, ">= 0"),
    ],
)
def test_membership_that_contradicts_itself_is_refused(
    fields: dict[str, object], match: str
) -> None:
    """Teams without one leader and issuer each, a leader outside its team, a member of an
    unknown team, a repeated agent or unsorted team ids are refused."""
    with pytest.raises(FieldError, match=match):
        _membership(**fields)


def test_membership_of_too_many_agents_is_refused() -> None:
    """A membership naming more than MAX_TEAM_AGENTS agents is oversized."""
    agents = tuple(f"a{i}" for i in range(MAX_TEAM_AGENTS + 1))
    with pytest.raises(OversizedError):
        _membership(
            team_ids=np.array([0], dtype=np.uint32),
            leaders=("a0",),
            issuers=("coord",),
            agents=agents,
            team_of=np.zeros(len(agents), dtype=np.uint32),
        )


def test_membership_lookups() -> None:
    """Leader, issuer and members are found by team id; an unknown team is a KeyError."""
    m = _membership()
    assert (m.leader(2), m.issuer(2), m.members(0)) == ("ugv2", "ugv2", ("ugv1", "mav1"))
    assert m.team_of_agent("nobody") is None
    with pytest.raises(KeyError):
        m.issuer(1)
