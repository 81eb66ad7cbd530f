"""What a coordinator restarted mid-run knows of the driving before it, and how its final
status says the run ended (issue 8): against a fake bus port, without Zenoh."""

from __future__ import annotations

import numpy as np
import pytest

from coordinator.allocation import NearestAllocator
from coordinator.errors import CoordinatorError
from coordinator.services.exploration import CoordinatorConfig, ExplorationCoordinator
from protocol import codec
from protocol.messages import CoordStatus, Report
from tests.coordinator.services.test_exploration import GEOMETRY, _handshake, _status
from tests.protocol.fake_port import FakePort

DRIVEN = np.array([[0.25, 0.25], [1.25, 0.25], [1.25, 1.25]], dtype=np.float32)


def test_a_restarted_coordinator_starts_a_record_from_the_agents_driven_path() -> None:
    """An agent that drove 2 m under an earlier coordinator: the new record's start is the
    path's first point (not where the agent stands), its path and distance include it."""
    port = FakePort()
    coord = _handshake(port)
    port.join("tandem/f/alive/agent/u1/za")
    status = _status(3, "za", last_iteration=7, distance_m=2.0, path_xy=DRIVEN)
    port.deliver("tandem/f/agent/u1/status", status)
    coord.loop.drain()
    record = coord.agents["u1"]
    assert record.start_xy == (0.25, 0.25) and (record.x_m, record.y_m) == (1.0, 1.0)
    assert np.array_equal(np.concatenate(record.path), DRIVEN)
    assert record.distance_m == 2.0


def test_the_status_path_is_taken_once_and_reports_go_on_from_it() -> None:
    """Repeated statuses replace the taken path (not append it); a report then adds its own
    drive after it, and its odometry counts."""
    port = FakePort()
    coord = _handshake(port)
    port.join("tandem/f/alive/agent/u1/za")
    for _ in range(3):
        port.deliver("tandem/f/agent/u1/status", _status(3, "za", distance_m=2.0, path_xy=DRIVEN))
    coord.loop.drain()
    drive = np.array([[1.25, 1.25], [1.75, 1.25]], dtype=np.float32)
    report = Report(
        iteration=8,
        agent_id="u1",
        epoch=3,
        outcome="horizon",
        distance_m=0.5,
        total_distance_m=2.5,
        last_map_seq=-1,
        x_m=1.75,
        y_m=1.25,
        path_xy=drive,
    )
    coord.agents["u1"].take_report(report)
    port.deliver("tandem/f/agent/u1/status", _status(3, "za", distance_m=2.5, path_xy=DRIVEN))
    coord.loop.drain()
    record = coord.agents["u1"]
    assert np.array_equal(np.concatenate(record.path), np.concatenate([DRIVEN, drive]))
    assert record.distance_m == 2.5 and record.start_xy == (0.25, 0.25)


def test_a_failed_join_says_so_in_the_done_status() -> None:
    """A join that times out ends the run with a "done" whose outcome is "failed" and whose
    reason is the join's error (an agent that did join leaves saying why)."""
    port = FakePort()
    config = CoordinatorConfig(fleet="f", map_wait_s=0.05, join_timeout_s=0.2, expected_agents=2)
    coord = ExplorationCoordinator(port, config, GEOMETRY, NearestAllocator())
    with pytest.raises(CoordinatorError, match="joined") as caught:
        coord.run()
    statuses: list[object] = [codec.decode(p) for k, p in port.puts if k.endswith("coord/status")]
    done = [s for s in statuses if isinstance(s, CoordStatus) and s.state == "done"]
    assert done and all(s.outcome == "failed" for s in done)
    assert done[-1].reason == str(caught.value)
