"""The time series a run records for coverage over time and mission time (issue 8, finding
16): one entry per map state, consistent with the final map, the same in one process and
across processes (sync iterations make them independent of timing)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from protocol.grid import FREE
from sims.fleet import run_in_process, run_processes
from sims.scenario import ExploreScenario
from tests.sims.small_world import write_two_rooms


@pytest.mark.timeout(120)
def test_time_series_agree_with_the_map_and_across_processes(tmp_path: Path) -> None:
    """newly_free partitions the final FREE cells over iterations + 1 map states, mission
    time grows by the longest drive each iteration, and both are identical with
    --processes."""
    scenario = ExploreScenario(
        world=str(write_two_rooms(tmp_path)),
        ugvs=2,
        starts=((1.0, 1.5), (1.0, 2.2)),
        laser_range_m=1.5,
        horizon_m=0.5,
    )
    one = run_in_process(scenario)
    many = run_processes(scenario)
    assert one.completed and one.first_iteration == 0
    assert len(one.newly_free) == len(one.mission_times_s) == one.iterations + 1
    free = np.concatenate(one.newly_free)
    assert np.unique(free).size == free.size  # each cell becomes FREE once
    np.testing.assert_array_equal(np.sort(free), np.flatnonzero(one.cells.reshape(-1) == FREE))
    steps = np.diff(one.mission_times_s)
    assert one.mission_times_s[0] == 0.0 and bool((steps > 0).all())
    # Every drive is at 0.5 m/s and at most horizon_m (0.5 m) long: at most 1 s each.
    assert bool((steps <= 1.0 + 1e-9).all())
    assert many.mission_times_s == one.mission_times_s
    assert [a.tolist() for a in many.newly_free] == [a.tolist() for a in one.newly_free]
