"""The centre's planning settings as a --config file, for the UGVs that stand in for it."""

from __future__ import annotations

import dataclasses
import tomllib

import pytest

from coordinator.exploration import ExplorationConfig
from coordinator.services.config import CoordinatorConfig
from coordinator.services.settings import PLANNING_FIELDS, planning_toml, settings_payload
from coordinator.team_config import TeamConfig
from coordinator.teams import TeamFormationConfig
from protocol import codec
from protocol.config import config_from_mapping
from protocol.errors import FieldError, OversizedError
from protocol.messages import MAX_SETTINGS_BYTES, PlannerSettings


def _loaded(text: str) -> CoordinatorConfig:
    return config_from_mapping(CoordinatorConfig, tomllib.loads(text), where="settings")


def _changed() -> CoordinatorConfig:
    """A centre set apart from the defaults in every planning table."""
    return CoordinatorConfig(
        fleet="site-b",
        expected_agents=6,
        max_iterations=77,
        report_timeout_s=12.5,
        map_wait_s=0.75,
        partition_timeout_s=45.0,
        exploration=ExplorationConfig(robot_radius_m=0.35, planner="exact"),
        team=TeamConfig(utility="uniform", max_mav_goals=3),
        teams=TeamFormationConfig(mode="forced", forced_k=3, path_cell_m=1.0),
        epoch=9,
        world_id="abcd",
    )


@pytest.mark.parametrize("config", [CoordinatorConfig(), _changed()], ids=["defaults", "changed"])
def test_the_file_gives_the_planning_fields_back(config: CoordinatorConfig) -> None:
    """Loading the file gives every planning field back exactly, and no other field."""
    loaded = _loaded(planning_toml(config))
    for name in PLANNING_FIELDS:
        assert getattr(loaded, name) == getattr(config, name), name
    assert loaded.fleet == CoordinatorConfig().fleet and loaded.epoch == 0
    assert loaded.world_id == "" and loaded.expected_agents == 1


def test_the_answer_names_its_coordinator_and_allocator() -> None:
    """The centre answers as 'coord', a stand-in as its host; the allocator travels."""
    centre = codec.decode(settings_payload(_changed(), "incremental"), PlannerSettings)
    assert (centre.issuer, centre.allocator) == ("coord", "incremental")
    assert _loaded(centre.config_toml).teams.forced_k == 3
    stand_in = dataclasses.replace(_changed(), stand_in_for="ugv3")
    assert codec.decode(settings_payload(stand_in, "ip"), PlannerSettings).issuer == "ugv3"


def test_malformed_settings_are_refused_with_the_reason() -> None:
    """Not TOML, too long, or an allocator name that is no key chunk: a clear error."""
    with pytest.raises(FieldError, match="not valid TOML"):
        PlannerSettings(issuer="coord", allocator="ip", config_toml="max_iterations = = 3")
    with pytest.raises(OversizedError, match="more than"):
        PlannerSettings(
            issuer="coord", allocator="ip", config_toml="#" * (MAX_SETTINGS_BYTES + 1)
        )  # fmt: skip
    with pytest.raises(FieldError, match="allocator"):
        PlannerSettings(issuer="coord", allocator="ip --config /x", config_toml="")
