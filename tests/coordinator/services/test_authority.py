"""Planner epochs and team membership of the coordinator's orders (issue 11)."""

from __future__ import annotations

from coordinator.allocation import NearestAllocator
from coordinator.services.authority import PlanningEpochs, TeamsBroadcast, one_team
from coordinator.services.exploration import CoordinatorConfig, ExplorationCoordinator
from coordinator.teams import TeamAssignment
from protocol import codec
from protocol.grid import GridGeometry
from protocol.messages import AgentStatus, TeamMembership
from tests.protocol.fake_port import FakePort

KINDS = {"ugv1": "ugv", "ugv2": "ugv", "mav1": "mav"}
TWO_TEAMS = TeamAssignment(
    team_of={"ugv1": 0, "mav1": 0, "ugv2": 1},
    members={0: ("ugv1", "mav1"), 1: ("ugv2",)},
    total_distance_m=30.0,
    k=2,
    reason="auto k",
)
ONE_TEAM = TeamAssignment(
    team_of={"ugv1": 0, "mav1": 0, "ugv2": 0},
    members={0: ("ugv1", "ugv2", "mav1")},
    total_distance_m=3.0,
    k=1,
    reason="below threshold",
)


def _status(agent: str, planner_epoch: int, issuer: str) -> AgentStatus:
    return AgentStatus(
        agent_id=agent,
        kind="ugv",
        state="ready",
        epoch=1,
        stamp_s=0.0,
        x_m=0.0,
        y_m=0.0,
        planner_epoch=planner_epoch,
        planner_issuer=issuer,
    )


def test_the_epoch_rises_only_when_an_agents_issuer_changes() -> None:
    """Same issuers keep the epoch; a hand-over and a hand-back raise it; a newcomer does not."""
    epochs = PlanningEpochs()
    central = dict.fromkeys(KINDS, "coord")
    led = {"ugv1": "ugv1", "mav1": "ugv1", "ugv2": "ugv2"}
    seen = [epochs.update(central), epochs.update(central), epochs.update(led)]
    seen += [epochs.update(led | {"ugv3": "ugv2"}), epochs.update(central)]
    assert seen == [0, 0, 1, 1, 2]


def test_a_restarted_coordinator_issues_above_what_its_agents_accepted() -> None:
    """A fresh coordinator told of agents taking orders of epoch 3 (its predecessor's) issues
    epoch 4; a status naming the authority it issued itself changes nothing."""
    epochs = PlanningEpochs()
    epochs.take_status(_status("ugv1", 3, "coord"))
    epochs.take_status(_status("ugv2", 1, "ugv2"))
    assert epochs.update(dict.fromkeys(KINDS, "coord")) == 4
    epochs.take_status(_status("ugv1", 4, "coord"))
    assert epochs.update(dict.fromkeys(KINDS, "coord")) == 4


def test_an_agent_ordered_by_another_planner_in_our_epoch_raises_it() -> None:
    """A status naming another issuer in the current epoch (a leader elsewhere) raises it."""
    epochs = PlanningEpochs()
    epochs.update(dict.fromkeys(KINDS, "coord"))
    epochs.take_status(_status("ugv2", 0, "ugv2"))
    assert epochs.epoch == 1


def test_teams_off_publish_one_team_once() -> None:
    """With teams off the whole fleet is team 0 under the centre, published once while it
    stays the same."""
    port = FakePort()
    teams = TeamsBroadcast(bus=port, fleet="f", epochs=PlanningEpochs())
    for iteration in range(3):
        issuer_of, epoch = teams.authorise(iteration, None, KINDS)
    (published,) = port.sent("/coord/teams", TeamMembership)
    assert issuer_of == dict.fromkeys(KINDS, "coord") and epoch == 0
    assert published.issuers == ("coord",) and published.leaders == ("ugv1",)
    assert sorted(published.members(0)) == sorted(KINDS)


def test_team_mode_publishes_every_iteration_with_leaders_as_issuers() -> None:
    """Several teams: each is ordered by its leader; one team: by the centre; membership goes
    out every iteration with the epoch its orders carry."""
    port = FakePort()
    teams = TeamsBroadcast(bus=port, fleet="f", epochs=PlanningEpochs())
    first = teams.authorise(0, ONE_TEAM, KINDS)
    split = teams.authorise(1, TWO_TEAMS, KINDS)
    merged = teams.authorise(2, ONE_TEAM, KINDS)
    assert first == (dict.fromkeys(KINDS, "coord"), 0)
    assert split == ({"ugv1": "ugv1", "mav1": "ugv1", "ugv2": "ugv2"}, 1)
    assert merged == (dict.fromkeys(KINDS, "coord"), 2)
    published = port.sent("/coord/teams", TeamMembership)
    assert [(m.iteration, m.epoch) for m in published] == [(0, 0), (1, 1), (2, 2)]
    assert published[1].issuers == ("ugv1", "ugv2") and published[1].members(0) == (
        "ugv1",
        "mav1",
    )


def test_one_team_of_nobody_is_empty() -> None:
    """No agents: no team."""
    assert one_team([]).k == 0 and one_team(["a"]).members == {0: ("a",)}


def test_the_coordinator_numbers_orders_above_an_agents_reported_authority() -> None:
    """An admitted agent reporting epoch 5 of another planner makes the coordinator's next
    orders epoch 6, and the membership publisher is declared with the others."""
    port = FakePort()
    geometry = GridGeometry(width=4, height=4, resolution_m=0.5)
    coord = ExplorationCoordinator(port, CoordinatorConfig(fleet="f"), geometry, NearestAllocator())
    coord._declare()
    port.join("tandem/f/alive/agent/u1/za")
    status = _status("u1", 5, "u7")
    port.deliver("tandem/f/agent/u1/status", codec.encode(status))
    coord.loop.drain()
    assert "tandem/f/coord/teams" in port.publishers
    assert coord.teams.authorise(0, None, {"u1": "ugv"}) == ({"u1": "coord"}, 6)
