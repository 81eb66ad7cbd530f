"""The peer-to-peer local algorithm over a loopback bus equals the centralized run exactly."""

from __future__ import annotations

import numpy as np
import pytest

from coordinator.tracking.generator import random_instance
from coordinator.tracking.local import run_local
from coordinator.tracking.model import TrackingProblem
from coordinator.tracking.views import rounds_needed
from sims.errors import TrackingRunError
from sims.tracking_p2p import P2PConfig, P2PFleet, P2PSolver


def _instance(seed: int, robots: int, weighted: bool) -> TrackingProblem:
    rng = np.random.default_rng(seed)
    return random_instance(
        rng,
        robots=robots,
        targets=int(rng.integers(robots, 2 * robots)),
        degree=float(rng.uniform(1.2, 2.2)),
        primitives_per_robot=int(rng.integers(2, 4)),
        weighted=weighted,
    )


@pytest.mark.parametrize(("seed", "robots", "h"), [(1, 6, 1), (2, 8, 1), (3, 10, 2), (4, 12, 1)])
def test_p2p_equals_centralized_local(endpoint: str, seed: int, robots: int, h: int) -> None:
    """Every robot's x and choice over the bus equal run_local's, in 3h rounds."""
    prob = _instance(seed, robots, weighted=seed % 2 == 0)
    central = run_local(prob, h, 0.1)
    cfg = P2PConfig(endpoint=endpoint, h=h, epsilon=0.1)
    with P2PFleet([r.robot_id for r in prob.robots], cfg) as fleet:
        step = fleet.solve_step(prob, 0)
    assert step.chosen == central.chosen
    assert step.x == central.x
    assert step.rounds == central.rounds == rounds_needed(h)
    assert all(s.rounds == rounds_needed(h) for s in step.peers.values())
    assert step.bytes_sent > 0 and step.bytes_received > 0


def test_solver_runs_consecutive_steps_on_different_problems(endpoint: str) -> None:
    """One fleet solves two different problems over the same robots, each exactly."""
    a = _instance(7, 6, weighted=False)
    b = _instance(8, 6, weighted=True)
    with P2PFleet([r.robot_id for r in a.robots], P2PConfig(endpoint=endpoint, h=1)) as fleet:
        solver = P2PSolver(fleet)
        sa, sb = solver.solve(a), solver.solve(b)
    assert sa.chosen == run_local(a, 1, 0.1).chosen
    assert sb.chosen == run_local(b, 1, 0.1).chosen
    assert [s.step for s in solver.steps] == [0, 1]
    assert sa.bytes_sent == solver.steps[0].bytes_sent > 0
    assert sb.bytes_received == solver.steps[1].bytes_received > 0


def test_fleet_refuses_a_problem_with_other_robots(endpoint: str) -> None:
    """A problem whose robot ids differ from the fleet's is refused before any round."""
    prob = _instance(3, 6, weighted=False)
    with (
        P2PFleet([1, 2, 3], P2PConfig(endpoint=endpoint, h=1)) as fleet,
        pytest.raises(TrackingRunError, match="differ"),
    ):
        fleet.solve_step(prob, 0)


def test_config_rejects_resend_interval_above_its_cap() -> None:
    """A least re-send wait above the longest one is refused."""
    with pytest.raises(TrackingRunError, match="resend_after_s"):
        P2PConfig(endpoint="tcp/127.0.0.1:1", resend_after_s=3.0, resend_max_s=1.0)
