"""Deployment through a standalone ``tandem-router``: every vehicle and the coordinator are
clients of a router process, as across hosts."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

from coordinator.services.result_io import load_result
from sims.endpoints import free_loopback_endpoint
from sims.fleet_commands import agent_argv, coordinator_argv
from sims.scenario import ExploreScenario
from tests.sims.small_world import write_two_rooms


def _as_client(argv: list[str], endpoint: str) -> list[str]:
    """Replace the launcher's own -m/-e/-l flags by a client connected to ``endpoint``."""
    last_mode_flag = len(argv) - 1 - argv[::-1].index("-m")  # not python's own "-m"
    head = argv[:last_mode_flag]
    return [*head, "-m", "client", "-e", endpoint]


@pytest.mark.timeout(180)
def test_exploration_through_a_standalone_router(tmp_path: Path) -> None:
    """Coordinator and agents as clients of tandem-router complete the run; the router
    stops cleanly on SIGTERM."""
    world = str(write_two_rooms(tmp_path))
    scenario = ExploreScenario(world=world, ugvs=2, starts=((1.0, 1.5), (1.0, 2.2)))
    endpoint = free_loopback_endpoint()
    result_path = tmp_path / "result.npz"
    router = subprocess.Popen([sys.executable, "-m", "cli.router", "-l", endpoint])
    procs: list[subprocess.Popen[bytes]] = []
    try:
        procs.append(
            subprocess.Popen(
                _as_client(coordinator_argv(scenario, endpoint, result_path), endpoint)
            )
        )
        for agent, start in zip(scenario.agent_ids, scenario.starts, strict=True):
            procs.append(
                subprocess.Popen(_as_client(agent_argv(scenario, agent, start, endpoint), endpoint))
            )
        assert procs[0].wait(timeout=120) == 0
        for proc in procs[1:]:
            assert proc.wait(timeout=30) == 0
        router.send_signal(signal.SIGTERM)
        assert (
            router.wait(timeout=30) == 128 + signal.SIGTERM
        )  # death by SIGTERM, as shells report it
    finally:
        for proc in [router, *procs]:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
    result = load_result(result_path)
    assert result.completed and set(result.agents) == {"ugv1", "ugv2"}
