"""A recorded in-process exploration: its map is in the file, and replay rebuilds it exactly:
in a plain fusion of the replayed deltas, and in a fresh coordinator that admits the
replayed agents through their stand-ins (recording.stand_in)."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from cli.record import explore_recorded
from coordinator.allocation import make_allocator
from coordinator.services.exploration import CoordinatorConfig, ExplorationCoordinator, RunResult
from gridmap.replica import MapReplica
from protocol import codec
from protocol.bus import Bus
from protocol.bus_config import BusConfig
from protocol.messages import MapDelta
from protocol.polling import wait_until
from protocol.port import Inbox
from recording import StandIns, final_maps, read_recording, replay
from sims.explore import ExploreRun
from sims.scenario import ExploreScenario


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[ExploreRun, Path]:
    """Two UGVs explore for four iterations with the bus recorded."""
    path = tmp_path_factory.mktemp("explore") / "run.mcap"
    scenario = ExploreScenario(world="room_with_corner", ugvs=2, max_iterations=4, fleet="rec")
    return explore_recorded(scenario, record=path, live=False), path


def test_the_recorded_coordinator_map_is_the_runs_merged_map(
    recorded: tuple[ExploreRun, Path],
) -> None:
    """The coordinator's last broadcast in the file equals the run's merged map."""
    run, path = recorded
    maps = final_maps(read_recording(path), coordinator_only=True)
    geometry, cells = maps["floor"]
    assert geometry == run.result.geometry
    np.testing.assert_array_equal(cells, run.result.cells)


def test_every_agent_published_its_deltas_in_the_file(recorded: tuple[ExploreRun, Path]) -> None:
    """Each agent's recorded deltas, with any resync snapshot, join to the merged map."""
    run, path = recorded
    recording = read_recording(path)
    keys = {m.key for m in recording.messages if m.key.endswith("/map")}
    assert keys == {f"tandem/rec/{who}/map" for who in ("coord", "agent/ugv1", "agent/ugv2")}
    np.testing.assert_array_equal(final_maps(recording)["floor"][1], run.result.cells)


def test_the_in_process_recorder_sees_every_delta_from_the_first(
    recorded: tuple[ExploreRun, Path],
) -> None:
    """Recording on the router session misses no start: seqs run 0, 1, ... and no resync."""
    _, path = recorded
    seqs: dict[str, list[int]] = {}
    for m in read_recording(path).messages:
        assert not m.key.endswith("/resync")
        if m.key.endswith("/map"):
            seqs.setdefault(m.key, []).append(codec.decode(m.payload, MapDelta).seq)
    assert seqs and all(s == list(range(len(s))) for s in seqs.values())


def test_replaying_the_agents_deltas_rebuilds_the_merged_map_exactly(
    recorded: tuple[ExploreRun, Path], endpoint: str
) -> None:
    """A fresh fusion fed by tandem-replay's puts ends with exactly the recorded merged map."""
    run, path = recorded
    recording = read_recording(path)
    wanted = sum(1 for m in recording.messages if "/agent/" in m.key and "/map" in m.key)
    fusion = MapReplica(run.result.geometry)
    inbox = Inbox()
    taken = 0
    with (
        Bus(BusConfig(mode="router", listen=(endpoint,), shared_memory=False)),
        Bus(BusConfig(mode="client", connect=(endpoint,), shared_memory=False)) as coord_bus,
        Bus(BusConfig(mode="client", connect=(endpoint,), shared_memory=False)) as replay_bus,
    ):
        coord_bus.subscribe("tandem/fresh/agent/*/map", inbox, "map")
        replay(replay_bus, recording, speed=float("inf"), fleet="fresh", wait_s=10)

        def fused_all() -> bool:
            nonlocal taken
            for envelope in inbox.drain():
                fusion.offer(codec.decode(envelope.payload, MapDelta))
                taken += 1
            return taken >= wanted

        assert wait_until(fused_all, 15)
    np.testing.assert_array_equal(fusion.cells, run.result.cells)


def test_a_fresh_coordinator_fed_by_a_replay_ends_with_the_recorded_merged_map(
    recorded: tuple[ExploreRun, Path], endpoint: str
) -> None:
    """A new coordinator on another fleet, fed the agents' replayed messages, fuses exactly
    the merged map of the recorded run (and admits every recorded agent)."""
    run, path = recorded
    recording = read_recording(path)
    config = CoordinatorConfig(
        fleet="again",
        expected_agents=2,
        max_iterations=run.result.iterations + 2,
        join_timeout_s=30,
        report_timeout_s=1,
        map_wait_s=1,
        partition_timeout_s=2,
        epoch=7,
    )
    results: list[RunResult] = []
    stop = threading.Event()
    client = BusConfig(mode="client", connect=(endpoint,), shared_memory=False)
    with (
        Bus(BusConfig(mode="router", listen=(endpoint,), shared_memory=False)),
        Bus(client) as coord_bus,
    ):
        coordinator = ExplorationCoordinator(
            coord_bus, config, run.result.geometry, make_allocator("nearest")
        )
        thread = threading.Thread(target=lambda: results.append(coordinator.run(stop)))
        thread.start()
        try:
            with Bus(client) as replay_bus:
                stand_ins = StandIns(replay_bus, recording, fleet="again")
                done = replay(
                    replay_bus,
                    recording,
                    speed=4.0,
                    fleet="again",
                    wait_s=10,
                    agents_only=True,
                    stand_ins=stand_ins,
                    linger_s=2.0,
                )
            # The stand-ins' tokens went with their session: the run ends without agents.
            thread.join(60)
        finally:
            stop.set()
            thread.join(10)
    assert done.matched and results
    result = results[0]
    assert sorted(result.agents) == ["ugv1", "ugv2"]
    np.testing.assert_array_equal(result.cells, run.result.cells)
