"""TOML configuration files for every component's Config dataclass."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from agents.base import AgentConfig
from coordinator.exploration import ExplorationConfig
from coordinator.services.exploration import CoordinatorConfig
from protocol.bus_config import BusConfig
from protocol.config import ConfigError, load_config
from sims.scenario import ExploreScenario


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "config.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("cls", [CoordinatorConfig, ExplorationConfig, BusConfig])
def test_empty_file_gives_the_defaults(tmp_path: Path, cls: Any) -> None:
    """An empty TOML file yields the dataclass's defaults."""
    assert cls.from_file(_write(tmp_path, "")) == cls()


def test_empty_agent_file_needs_only_the_id(tmp_path: Path) -> None:
    """Agent and scenario configs need their one required key; the rest are defaults."""
    assert AgentConfig.from_file(_write(tmp_path, 'agent_id = "ugv1"\n')) == AgentConfig(
        agent_id="ugv1"
    )
    assert ExploreScenario.from_file(_write(tmp_path, 'world = "corridor"\n')) == ExploreScenario(
        world="corridor"
    )


def test_nested_tables_and_tuples(tmp_path: Path) -> None:
    """Nested dataclasses are tables; tuples are arrays; ints are accepted for floats."""
    text = "expected_agents = 3\n[exploration]\nrobot_radius_m = 1\n"
    config = CoordinatorConfig.from_file(_write(tmp_path, text))
    assert config.expected_agents == 3 and config.exploration.robot_radius_m == 1.0
    bus = BusConfig.from_file(_write(tmp_path, 'connect = ["tcp/127.0.0.1:7447"]\n'))
    assert bus.connect == ("tcp/127.0.0.1:7447",)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("expected_agent = 3\n", "unknown key"),
        ("expected_agents = 'three'\n", "must be int"),
        ("expected_agents = 0\n", "expected_agents must be >= 1"),
        ("expected_agents = \n", "not valid TOML"),
        ("[exploration]\nrobot_radius_m = -1.0\n", "robot_radius_m"),
    ],
)
def test_bad_files_say_what_is_wrong(tmp_path: Path, text: str, match: str) -> None:
    """Unknown keys, wrong types, invalid values and broken TOML are ConfigErrors."""
    with pytest.raises(ConfigError, match=match):
        load_config(CoordinatorConfig, _write(tmp_path, text))


def test_missing_file(tmp_path: Path) -> None:
    """A missing file is a ConfigError naming it."""
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(CoordinatorConfig, tmp_path / "absent.toml")
