"""Team membership and planning authority reach the vehicles of an in-process run (issue 11)."""

from __future__ import annotations

from pathlib import Path

import pytest

from agents.explorer import ExplorerAgent
from sims.fleet import run_in_process
from sims.scenario import ExploreScenario
from tests.sims.small_world import write_two_rooms

STARTS = ((1.0, 1.5), (1.0, 2.2), (2.0, 1.0))


@pytest.fixture
def world(tmp_path: Path) -> str:
    """A small two-room world."""
    return str(write_two_rooms(tmp_path))


def test_membership_reaches_every_vehicle_of_a_team_run(world: str) -> None:
    """With two forced teams every vehicle knows the team the coordinator formed for it in
    the iteration it last heard of, and takes its orders from that team's leader."""
    scenario = ExploreScenario(world=world, ugvs=3, starts=STARTS, teams="2", seed=1)
    vehicles: dict[str, ExplorerAgent] = {}
    result = run_in_process(scenario, vehicles=vehicles)
    history = {entry["iteration"]: entry for entry in result.teams}
    assert sorted(vehicles) == ["ugv1", "ugv2", "ugv3"]
    for agent_id, agent in vehicles.items():
        team = agent.authority.team
        assert team is not None, agent_id
        entry = history[team.iteration]
        teams, leaders = entry["teams"], entry["leaders"]
        assert isinstance(teams, dict) and isinstance(leaders, dict)
        assert agent_id in teams[str(team.team_id)] and team.leader == leaders[str(team.team_id)]
        assert team.issuer == team.leader and agent.stats.team == team.team_id
        assert agent.authority.issuer == team.issuer and agent.authority.epoch == team.epoch


def test_teams_off_is_one_team_under_the_centre(world: str) -> None:
    """With teams off every vehicle is told it is in team 0 and takes orders of epoch 0 from
    the central coordinator, rejecting none."""
    scenario = ExploreScenario(world=world, ugvs=3, starts=STARTS, seed=1)
    vehicles: dict[str, ExplorerAgent] = {}
    run_in_process(scenario, vehicles=vehicles)
    for agent_id, agent in vehicles.items():
        assert agent.stats.team == 0, agent_id
        assert (agent.authority.epoch, agent.authority.issuer) == (0, "coord"), agent_id
        assert not agent.stats.rejected, agent_id
