"""A run result survives its file: the time series for coverage and mission time included."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from coordinator.services.exploration import AgentRecord, RunResult
from coordinator.services.result_io import ResultFileError, load_result, save_result
from protocol.grid import GridGeometry

GEO = GridGeometry(width=3, height=2, resolution_m=0.5)


def _result() -> RunResult:
    record = AgentRecord(agent_id="u1", distance_m=2.5, start_xy=(0.25, 0.25), drops=1)
    record.path = [np.array([[0.0, 0.0], [1.0, 0.5]], dtype=np.float32)]
    return RunResult(
        completed=True,
        iterations=9,
        agents={"u1": record},
        cells=np.array([[0, 0, 100], [-1, 0, -1]], dtype=np.int8),
        geometry=GEO,
        iteration_times_s=[0.1, 0.2],
        allocation_times_s=[0.01, 0.02],
        rejected=Counter({"FieldError": 2}),
        wall_time_s=3.0,
        frontier_cells=np.zeros((0, 2), dtype=np.int64),
        mission_times_s=[0.0, 1.5, 4.25],
        newly_free=[
            np.array([0, 1], dtype=np.uint32),
            np.zeros(0, dtype=np.uint32),
            np.array([4], dtype=np.uint32),
        ],
        first_iteration=7,
    )


def test_the_time_series_round_trip(tmp_path: Path) -> None:
    """Mission times, newly free cells per map state (empty ones too) and the first
    iteration load as saved."""
    path = tmp_path / "result.npz"
    save_result(_result(), path)
    loaded = load_result(path)
    assert loaded.mission_times_s == [0.0, 1.5, 4.25] and loaded.first_iteration == 7
    assert [a.tolist() for a in loaded.newly_free] == [[0, 1], [], [4]]
    assert all(a.dtype == np.uint32 for a in loaded.newly_free)
    assert loaded.agents["u1"].distance_m == 2.5 and loaded.iterations == 9


def test_a_file_without_the_time_series_still_loads(tmp_path: Path) -> None:
    """A result written before the time series existed loads with empty ones."""
    path = tmp_path / "old.npz"
    save_result(_result(), path)
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files if not k.startswith("newly_free")}
    meta = json.loads(bytes(arrays["meta"]).decode())
    del meta["mission_times_s"], meta["first_iteration"]
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez_compressed(path, **arrays)
    loaded = load_result(path)
    assert loaded.mission_times_s == [] and loaded.newly_free == [] and loaded.first_iteration == 0


def test_counts_that_do_not_add_up_are_refused(tmp_path: Path) -> None:
    """A newly_free array that its counts do not split is not a tandem result."""
    path = tmp_path / "bad.npz"
    save_result(_result(), path)
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["newly_free_counts"] = np.array([5, 0, 1], dtype=np.int64)
    np.savez_compressed(path, **arrays)
    with pytest.raises(ResultFileError, match="newly_free"):
        load_result(path)


def test_why_a_run_stopped_round_trips_and_a_bad_word_is_refused(tmp_path: Path) -> None:
    """RunResult.stopped loads as saved; an older file without it loads None; a value that is
    not a word or null is not a tandem result."""
    path = tmp_path / "result.npz"
    result = _result()
    result.completed, result.stopped = False, "no_mavs"
    save_result(result, path)
    assert load_result(path).stopped == "no_mavs"
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(bytes(arrays["meta"]).decode())
    for value, loads in ((None, True), ("absent", True), (5, False)):
        if value == "absent":
            meta.pop("stopped", None)
        else:
            meta["stopped"] = value
        arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
        np.savez_compressed(path, **arrays)
        if loads:
            assert load_result(path).stopped is None
        else:
            with pytest.raises(ResultFileError, match="stopped must be a word or null"):
                load_result(path)
