"""The command lines that run a scenario as processes: ``tandem-agent`` and
``tandem-coordinator``, with the scenario's parameters as flags."""

from __future__ import annotations

import sys
from pathlib import Path

from sims.scenario import ExploreScenario

__all__ = ["agent_argv", "coordinator_argv"]


def agent_argv(
    scenario: ExploreScenario,
    agent_id: str,
    start: tuple[float, float],
    endpoint: str,
    *,
    world: str | None = None,
) -> list[str]:
    """The ``tandem-agent`` command line for one vehicle of the scenario (a MAV if
    ``agent_id`` is one of :attr:`ExploreScenario.mav_ids`); ``world`` replaces the
    scenario's (e.g. the furnished world written by :func:`sims.run_world.write_run_world`)."""
    mav = agent_id in scenario.mav_ids
    if mav:
        vehicle = [
            "--robot-radius-m",
            repr(scenario.mav_radius_m),
            "--altitude-m",
            repr(scenario.mav_altitude_m),
        ]
    else:
        vehicle = [
            "--robot-radius-m",
            repr(scenario.robot_radius_m),
            "--laser-range-m",
            repr(scenario.laser_range_m),
            "--laser-resolution-deg",
            repr(scenario.laser_resolution_deg),
        ]
    return [
        sys.executable,
        "-m",
        "cli.agent",
        "--id",
        agent_id,
        "--kind",
        "mav" if mav else "ugv",
        "--fleet",
        scenario.fleet,
        "--world",
        scenario.world if world is None else world,
        # One word with "=": a negative X would otherwise read as an option.
        f"--start={start[0]!r},{start[1]!r}",
        "--speed-mps",
        repr(scenario.speed_mps),
        *vehicle,
        "--horizon-m",
        repr(scenario.horizon_m),
        "--sense-step-m",
        repr(scenario.sense_step_m),
        "-m",
        "client",
        "-e",
        endpoint,
    ]


def coordinator_argv(
    scenario: ExploreScenario,
    endpoint: str,
    result_path: Path,
    *,
    world: str | None = None,
    config: Path | None = None,
) -> list[str]:
    """The ``tandem-coordinator`` command line for the scenario; ``world`` replaces the
    scenario's (e.g. the UGV floor map written by :func:`sims.run_world.write_run_world`),
    ``config`` is a ``--config`` file (the team settings
    :func:`sims.fleet.run_processes` writes when they are not the defaults)."""
    extra = [] if config is None else ["--config", str(config)]
    return [
        sys.executable,
        "-m",
        "cli.coordinator",
        "--fleet",
        scenario.fleet,
        "--world",
        scenario.world if world is None else world,
        "--expect",
        str(scenario.ugvs + scenario.mavs),
        "--allocator",
        scenario.allocator,
        "--max-iterations",
        str(scenario.max_iterations),
        "--robot-radius-m",
        repr(scenario.robot_radius_m),
        "--result",
        str(result_path),
        *extra,
        "-m",
        "router",
        "-l",
        endpoint,
    ]
