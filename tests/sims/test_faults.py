"""Faults during exploration: bad messages on the wire, a killed agent, a restarted agent."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import msgpack
import numpy as np
import pytest

from coordinator.services.exploration import IterationInfo
from coordinator.services.result_io import load_result
from protocol import codec
from protocol.bus import Bus, Inbox
from protocol.bus_config import BusConfig
from protocol.grid import GridGeometry
from protocol.messages import AgentStatus, CoordStatus, MapDelta, Report
from sims.endpoints import free_loopback_endpoint
from sims.fleet import run_in_process
from sims.fleet_commands import agent_argv, coordinator_argv
from sims.scenario import ExploreScenario
from sims.starts import resolve_starts
from sims.worlds import load_world


def _bad_payloads(geometry: GridGeometry) -> list[tuple[str, bytes]]:
    """(stream, payload) pairs, each wrong in one way, all claiming to be from ugv1."""
    good_delta = MapDelta(
        agent_id="ugv1",
        epoch=1,
        seq=1000,
        layer="floor",
        geometry=geometry,
        indices=np.array([5], dtype=np.uint32),
        values=np.array([100], dtype=np.int8),
    )
    body = msgpack.unpackb(codec.encode(good_delta))[2]
    off_grid = dict(body, indices=np.array([geometry.size + 7], dtype="<u4").tobytes())
    status = msgpack.unpackb(
        codec.encode(
            AgentStatus(
                agent_id="ugv1", kind="ugv", state="ready", epoch=1, stamp_s=0, x_m=1, y_m=1
            )
        )
    )[2]
    report = msgpack.unpackb(
        codec.encode(
            Report(
                iteration=0,
                agent_id="ugv1",
                epoch=1,
                outcome="reached",
                distance_m=1,
                total_distance_m=1,
                last_map_seq=0,
                x_m=1,
                y_m=1,
            )
        )
    )[2]
    other_grid = MapDelta(
        agent_id="ugv1",
        epoch=1,
        seq=0,
        layer="floor",
        geometry=GridGeometry(width=3, height=3, resolution_m=1.0),
        indices=np.array([1], dtype=np.uint32),
        values=np.array([100], dtype=np.int8),
    )
    v = codec.SCHEMA_VERSION
    return [
        ("map", b"\xc1\xff garbage"),
        ("map", msgpack.packb([v + 1, "MapDelta", body])),
        ("map", msgpack.packb([v, "MapDelta", dict(body, seq="7")])),
        ("map", msgpack.packb([v, "MapDelta", off_grid])),
        ("map", codec.encode(other_grid)),
        (
            "map",
            msgpack.packb(
                [
                    v,
                    "MapDelta",
                    dict(body, indices=b"\x00" * (4 * 17_000_000), values=b"\x00" * 17_000_000),
                ]
            ),
        ),
        ("status", msgpack.packb([v, "AgentStatus", dict(status, x_m=math.nan)])),
        ("report", msgpack.packb([v, "Report", dict(report, y_m=math.inf)])),
        ("report", msgpack.packb([v, "Teleport", {}])),
    ]


EXPECTED_REJECTIONS = {
    "DecodeError": 1,
    "SchemaVersionError": 1,
    "FieldError": 4,
    "MapMismatchError": 1,
    "OversizedError": 1,
    "UnknownMessageError": 1,
}


def test_bad_messages_are_counted_and_change_nothing(tmp_path: Path) -> None:
    """Malformed, mistyped, NaN, off-grid and oversized messages are rejected by kind and
    the run ends exactly as a clean run does."""
    scenario = ExploreScenario(world="room_with_corner", ugvs=2, seed=5)
    clean = run_in_process(scenario)
    geometry = load_world(scenario.world).geometry
    endpoint = free_loopback_endpoint()
    go, sent = threading.Event(), threading.Event()

    def publish() -> None:
        # Not on the coordinator's thread: a blocking put of the 85 MB payload must not hold
        # the thread whose session has to receive it. The client session opens once the
        # router is up (clients wait for their router), and puts wait for matching.
        if not go.wait(120):
            return
        with Bus(BusConfig(mode="client", connect=(endpoint,))) as saboteur:
            for stream, payload in _bad_payloads(geometry):
                pub = saboteur.publisher(f"tandem/{scenario.fleet}/agent/ugv1/{stream}", "control")
                assert saboteur.wait_matched([pub], 30)
                pub.put(payload)
            sent.set()

    def sabotage(info: IterationInfo) -> None:
        if info.iteration == 0:
            go.set()
            sent.wait(120)

    thread = threading.Thread(target=publish)
    thread.start()
    attacked = run_in_process(scenario, progress=sabotage, endpoint=endpoint)
    go.set()
    thread.join(120)
    assert sent.is_set()
    assert dict(attacked.rejected) == EXPECTED_REJECTIONS
    assert attacked.completed and attacked.iterations == clean.iterations
    np.testing.assert_array_equal(attacked.cells, clean.cells)
    assert {a: r.distance_m for a, r in attacked.agents.items()} == {
        a: r.distance_m for a, r in clean.agents.items()
    }


@pytest.mark.timeout(240)
def test_killed_agent_is_dropped_and_a_restart_rejoins(tmp_path: Path) -> None:
    """SIGKILL an agent mid-run: the coordinator drops it within the lease and goes on; the
    same id restarted rejoins; the final map holds every cell it mapped before dying."""
    # Short drives (~280 iterations): the run must outlast a restart (a new Python process,
    # ~1.5-2 s) with work left for it; at 5 m drives one UGV finished it first.
    scenario = ExploreScenario(
        world="room_with_corner", ugvs=2, seed=2, fleet="faults", horizon_m=0.5
    )
    starts = resolve_starts(scenario, load_world(scenario.world))
    endpoint = free_loopback_endpoint()
    result_path = tmp_path / "result.npz"
    coordinator = subprocess.Popen(coordinator_argv(scenario, endpoint, result_path))
    agents = {
        a: subprocess.Popen(agent_argv(scenario, a, s, endpoint))
        for a, s in zip(scenario.agent_ids, starts, strict=True)
    }
    restarted: subprocess.Popen[bytes] | None = None
    try:
        with Bus(BusConfig(mode="client", connect=(endpoint,))) as observer:
            inbox = Inbox()
            observer.subscribe("tandem/faults/coord/status", inbox, "status")
            observer.subscribe("tandem/faults/agent/ugv2/report", inbox, "report")
            observer.subscribe("tandem/faults/agent/ugv2/map", inbox, "map")
            before_kill: list[MapDelta] = []
            deadline = time.monotonic() + 120
            # 1. Let ugv2 work for two iterations, recording what it maps.
            while time.monotonic() < deadline:
                env = inbox.get(1.0)
                if env is None:
                    continue
                if env.tag == "map":
                    before_kill.append(codec.decode(env.payload, MapDelta))
                if env.tag == "report" and codec.decode(env.payload, Report).iteration >= 2:
                    break
            else:
                pytest.fail("ugv2 never reported iteration 2")
            os.kill(agents["ugv2"].pid, signal.SIGKILL)
            killed_at = time.monotonic()
            # 2. The coordinator's next iteration runs without it, within the lease.
            noticed_at = None
            while time.monotonic() < killed_at + 30:
                env = inbox.get(1.0)
                if env is not None and env.tag == "map":
                    before_kill.append(codec.decode(env.payload, MapDelta))
                if env is not None and env.tag == "status":
                    status = codec.decode(env.payload, CoordStatus)
                    if status.state == "running" and status.agents == ("ugv1",):
                        noticed_at = time.monotonic()
                        break
            assert noticed_at is not None, "the coordinator kept waiting for the dead agent"
            assert noticed_at - killed_at < 10.0  # Zenoh's default link lease
            # 3. The same id comes back and is planned for again.
            restarted = subprocess.Popen(agent_argv(scenario, "ugv2", starts[1], endpoint))
            rejoined = False
            while time.monotonic() < killed_at + 90 and coordinator.poll() is None:
                env = inbox.get(1.0)
                if env is not None and env.tag == "status":
                    status = codec.decode(env.payload, CoordStatus)
                    if "ugv2" in status.agents:
                        rejoined = True
                        break
            assert rejoined, "the restarted agent was not included again"
        assert coordinator.wait(timeout=120) == 0
    finally:
        for proc in [coordinator, *agents.values(), *([restarted] if restarted else [])]:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
    result = load_result(result_path)
    assert result.completed
    assert result.agents["ugv2"].drops >= 1
    flat = result.cells.reshape(-1)
    for delta in before_kill:
        assert bool(np.all(flat[delta.indices] >= delta.values))


@pytest.mark.timeout(180)
def test_hung_agent_is_dropped_after_its_lease(tmp_path: Path) -> None:
    """A frozen agent (SIGSTOP) is dropped once its 2 s lease runs out, not before, and the
    run completes without it."""
    scenario = ExploreScenario(world="room_with_corner", ugvs=2, seed=4, fleet="hung")
    starts = resolve_starts(scenario, load_world(scenario.world))
    endpoint = free_loopback_endpoint()
    result_path = tmp_path / "result.npz"
    procs = [subprocess.Popen(coordinator_argv(scenario, endpoint, result_path))]
    procs += [
        subprocess.Popen(agent_argv(scenario, a, s, endpoint))
        for a, s in zip(scenario.agent_ids, starts, strict=True)
    ]
    try:
        with Bus(BusConfig(mode="client", connect=(endpoint,))) as observer:
            inbox = Inbox()
            observer.subscribe("tandem/hung/coord/status", inbox, "status")
            observer.subscribe("tandem/hung/agent/ugv2/report", inbox, "report")
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                env = inbox.get(1.0)
                if (
                    env is not None
                    and env.tag == "report"
                    and (codec.decode(env.payload, Report).iteration >= 1)
                ):
                    break
            else:
                pytest.fail("ugv2 never reported iteration 1")
            os.kill(procs[2].pid, signal.SIGSTOP)
            frozen_at = time.monotonic()
            noticed_at = None
            while time.monotonic() < frozen_at + 30:
                env = inbox.get(0.5)
                if env is not None and env.tag == "status":
                    status = codec.decode(env.payload, CoordStatus)
                    if status.state == "running" and status.agents == ("ugv1",):
                        noticed_at = time.monotonic()
                        break
            assert noticed_at is not None, "the coordinator never dropped the frozen agent"
            assert 1.0 < noticed_at - frozen_at < 8.0
        assert procs[0].wait(timeout=120) == 0
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
    assert load_result(result_path).completed
