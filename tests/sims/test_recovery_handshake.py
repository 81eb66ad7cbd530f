"""The join handshake between deployed processes: another world, or an id already taken,
is refused on both sides with a message that says what to fix (issue 8, findings 7, 8)."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from gridmap.fingerprint import map_fingerprint
from gridmap.map_server import load_map
from protocol import codec
from protocol.bus import Bus, Inbox
from protocol.bus_config import BusConfig
from protocol.messages import AgentStatus
from sims.endpoints import free_loopback_endpoint
from tests.sims.small_world import write_two_rooms


def _coordinator(world: Path, endpoint: str, expect: int) -> list[str]:
    return [
        sys.executable,
        "-m",
        "cli.coordinator",
        "--fleet",
        "hs",
        "--world",
        str(world),
        "--expect",
        str(expect),
        "-m",
        "router",
        "-l",
        endpoint,
    ]


def _agent(world: Path, endpoint: str, start: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "cli.agent",
        "--id",
        "ugv1",
        "--fleet",
        "hs",
        "--world",
        str(world),
        f"--start={start}",
        "-m",
        "client",
        "-e",
        endpoint,
    ]


def _finish(proc: subprocess.Popen[str]) -> tuple[int, str]:
    _, err = proc.communicate(timeout=30)
    return proc.returncode, err


@pytest.mark.timeout(90)
def test_an_agent_on_another_world_is_refused_on_both_sides(tmp_path: Path) -> None:
    """Same grid, one wall more: the coordinator names both fingerprints and the agent and
    exits 2 at once (no "completed after 0 iterations"); the agent exits 2 saying why."""
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    world_a = write_two_rooms(tmp_path / "a")
    world_b = write_two_rooms(tmp_path / "b")
    pgm = world_b.with_suffix(".pgm")
    image = bytearray(pgm.read_bytes())
    pixels = len(image) - 90 * 34  # after the header: 34 rows of 90 pixels
    image[pixels + 10 * 90 + 30] = 0  # one wall pixel more: another world on the same grid
    pgm.write_bytes(bytes(image))
    id_a, id_b = map_fingerprint(load_map(world_a)), map_fingerprint(load_map(world_b))
    assert id_a != id_b
    endpoint = free_loopback_endpoint()
    started = time.monotonic()
    coordinator = subprocess.Popen(
        _coordinator(world_a, endpoint, 1), stderr=subprocess.PIPE, text=True
    )
    agent = subprocess.Popen(
        _agent(world_b, endpoint, "1.0,1.5"), stderr=subprocess.PIPE, text=True
    )
    try:
        code, err = _finish(coordinator)
        agent_code, agent_err = _finish(agent)
    finally:
        for proc in (coordinator, agent):
            if proc.poll() is None:
                proc.kill()
            proc.wait()
    assert time.monotonic() - started < 30  # not the 60 s join timeout
    assert code == 2, err
    assert "tandem-coordinator: error: only 0 of 1 agents joined; refused" in err
    assert id_a in err and id_b in err and "ugv1" in err
    assert "completed" not in err
    assert agent_code == 2, agent_err
    assert "refused" in agent_err and f"runs on world {id_b}" in agent_err


@pytest.mark.timeout(90)
def test_a_second_live_process_with_a_taken_id_is_refused(tmp_path: Path) -> None:
    """Two live agents with id ugv1: the second is refused on both sides ("taken by
    another live process"), the coordinator says so instead of a bare join timeout, and the
    first is told the run failed (and exits 1)."""
    world = write_two_rooms(tmp_path)
    endpoint = free_loopback_endpoint()
    coordinator = subprocess.Popen(
        _coordinator(world, endpoint, 2), stderr=subprocess.PIPE, text=True
    )
    first = subprocess.Popen(_agent(world, endpoint, "1.0,1.5"), stderr=subprocess.PIPE, text=True)
    second: subprocess.Popen[str] | None = None
    try:
        with Bus(BusConfig(mode="client", connect=(endpoint,))) as observer:
            inbox = Inbox()
            observer.subscribe("tandem/hs/agent/ugv1/status", inbox, "status")
            env = inbox.get(30)
            assert env is not None, "the first agent never announced itself"
            first_epoch = codec.decode(env.payload, AgentStatus).epoch
            second = subprocess.Popen(
                _agent(world, endpoint, "1.0,2.2"), stderr=subprocess.PIPE, text=True
            )
            code, err = _finish(coordinator)
        second_code, second_err = _finish(second)
        first_code, first_err = _finish(first)
    finally:
        for proc in (coordinator, first, *([second] if second else [])):
            if proc.poll() is None:
                proc.kill()
            proc.wait()
    assert code == 2, err
    assert "only 1 of 2 agents joined; refused: agent id ugv1 is taken by another live" in err
    assert f"epoch {first_epoch}" in err
    assert second_code == 2, second_err
    assert "tandem-agent: error:" in second_err and "taken by another live process" in second_err
    assert first_code == 1, first_err  # its run failed at the join
    assert "(failed: only 1 of 2 agents joined" in first_err


@pytest.mark.timeout(90)
def test_an_agent_whose_run_failed_at_join_says_why_and_exits_1(tmp_path: Path) -> None:
    """The coordinator gives up at its join timeout (1 of 2 agents, exit 2): the agent that
    did join logs the failure the final status carries and exits 1, not 0."""
    world = write_two_rooms(tmp_path)
    endpoint = free_loopback_endpoint()
    coordinator = subprocess.Popen(
        [*_coordinator(world, endpoint, 2), "--join-timeout-s", "4"],
        stderr=subprocess.PIPE,
        text=True,
    )
    agent = subprocess.Popen(_agent(world, endpoint, "1.0,1.5"), stderr=subprocess.PIPE, text=True)
    try:
        code, err = _finish(coordinator)
        agent_code, agent_err = _finish(agent)
    finally:
        for proc in (coordinator, agent):
            if proc.poll() is None:
                proc.kill()
            proc.wait()
    assert code == 2, err
    assert "only 1 of 2 agents joined" in err
    assert agent_code == 1, agent_err
    assert "the coordinator ended the run after 0 iterations (failed: " in agent_err
    assert "only 1 of 2 agents joined" in agent_err
