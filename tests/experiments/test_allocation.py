"""Tests of ``tandem-sim experiment allocation`` (Dewan et al. 2013 Fig. 4)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from cli.sim import main
from coordinator.allocation import ALLOCATORS
from experiments.allocation_config import RunSpec, parse_counts
from experiments.allocation_rows import IterationRow, RunRow
from experiments.allocation_run import run_one
from experiments.allocation_summary import compare
from experiments.errors import ExperimentError
from tests.experiments.sweep_cli import PNG, assert_user_error, read_csv

PROG = "tandem-sim experiment allocation: error:"
#: Two worker processes, 2 UGV counts x 3 allocators x 1 seed, capped at 4 iterations.
TINY = [
    "experiment", "allocation", "--worlds", "room_with_corner", "--furnish", "2",
    "--ugv", "1..2", "--mav", "1", "--runs", "1", "--max-iterations", "4",
    "--allocators", "ip,incremental,ip-relaxed", "--jobs", "2", "--no-progress",
]  # fmt: skip


@pytest.fixture(scope="module")
def out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One tiny sweep through the whole command, shared by the tests below."""
    folder = tmp_path_factory.mktemp("allocation-experiment")
    assert main([*TINY, "--out", str(folder)]) == 0
    return folder


def test_runs_csv_has_one_row_per_run(out: Path) -> None:
    """allocation_runs.csv: the RunRow fields as columns, one row per (UGVs, allocator, seed)."""
    rows = read_csv(out / "allocation_runs.csv")
    assert list(rows[0]) == [f.name for f in dataclasses.fields(RunRow)]
    got = sorted((r["ugvs"], r["allocator"], r["seed"]) for r in rows)
    want = sorted((u, a, "0") for u in ("1", "2") for a in ("ip", "incremental", "ip-relaxed"))
    assert got == want
    assert all(r["stopped"] in ("", "max_iterations") for r in rows)
    assert all(int(r["agents"]) == int(r["ugvs"]) + 1 for r in rows)


def test_iterations_csv_matches_runs(out: Path) -> None:
    """allocation_iterations.csv holds one row per iteration of every run."""
    runs = read_csv(out / "allocation_runs.csv")
    its = read_csv(out / "allocation_iterations.csv")
    assert list(its[0]) == [f.name for f in dataclasses.fields(IterationRow)]
    for r in runs:
        mine = [i for i in its if (i["ugvs"], i["allocator"]) == (r["ugvs"], r["allocator"])]
        assert len(mine) == int(r["iterations"])
        assert all(int(i["frontiers"]) >= 0 for i in mine)


def test_plots_written(out: Path) -> None:
    """The four Fig. 4 pictures are PNG files (relaxed.png because ip-relaxed ran)."""
    for name in ("distance.png", "time.png", "time_vs_frontiers.png", "relaxed.png"):
        assert (out / name).read_bytes()[:8] == PNG


def test_compare_csv_has_ratio(out: Path) -> None:
    """allocation_compare.csv: one row per UGV count with the ip/incremental ratio."""
    rows = read_csv(out / "allocation_compare.csv")
    assert [r["ugvs"] for r in rows] == ["1", "2"]
    for r in rows:
        assert float(r["ratio_ip_incremental"]) == pytest.approx(
            float(r["ip_m"]) / float(r["incremental_m"])
        )


def test_worker_run_equals_in_process_run(out: Path) -> None:
    """A run in a spawned worker gives the same distances and iterations as in this process."""
    rows = read_csv(out / "allocation_runs.csv")
    pooled = next(r for r in rows if r["ugvs"] == "2" and r["allocator"] == "ip-relaxed")
    here = run_one(
        RunSpec(
            world="room_with_corner",
            ugvs=2,
            mavs=1,
            allocator="ip-relaxed",
            seed=0,
            furnish=2,
            max_iterations=4,
        )
    ).row
    assert here.iterations == int(pooled["iterations"])
    assert here.agent_distances_m == pooled["agent_distances_m"]


def test_variant_leaves_the_registry_alone() -> None:
    """An experiment-only variant is not left in the coordinator's registry after its run."""
    before = sorted(ALLOCATORS)
    spec = RunSpec(world="corridor", ugvs=1, mavs=0, allocator="ip-relaxed", seed=0)
    assert run_one(dataclasses.replace(spec, max_iterations=1)).row.iterations == 1
    assert sorted(ALLOCATORS) == before


def test_parse_counts() -> None:
    """N, A..B and comma lists of them give sorted distinct counts."""
    assert parse_counts("2..4,7,3") == (2, 3, 4, 7)
    assert parse_counts("5") == (5,)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--ugv", "8..2"], "range '8..2' is empty"),
        (["--ugv", "x"], "must be an integer, a range A..B"),
        (["--ugv", "0..2"], "must be >= 1"),
        (["--runs", "-1"], "runs must be >= 1, got -1"),
        (["--mav", "-2"], "mavs must be >= 0, got -2"),
        (["--jobs", "0"], "jobs must be >= 1, got 0"),
        (["--worlds", "room_with_corner,atlantis"], "unknown world(s) ['atlantis']"),
        (["--allocators", "ip,magic"], "unknown allocator(s) ['magic']"),
        (["--allocators", ","], "give at least one allocator"),
    ],
)
def test_bad_input_is_a_specific_error(
    flags: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Bad ranges, counts, worlds and allocators exit 2 with the command's error line."""
    argv = ["experiment", "allocation", "--worlds", "corridor", "--ugv", "1", "--runs", "1"]
    assert_user_error([*argv, *flags], tmp_path / "o", PROG, message, capsys)


def _row(allocator: str, seed: int, distance: float, completed: bool = True) -> RunRow:
    return RunRow(
        world="w", ugvs=2, mavs=1, agents=3, allocator=allocator, seed=seed,
        completed=completed, iterations=5, total_distance_m=distance,
        distance_per_agent_m=distance / 3, ugv_distance_m=distance, mav_distance_m=0.0,
        agent_distances_m="", coverage_floor=1.0, coverage_elevated=1.0, coverage_total=1.0,
        iteration_time_median_s=0.1, planning_time_median_s=0.05,
        allocation_time_median_s=0.001, ip_build_time_median_s=0.0005,
        ip_solve_time_median_s=0.0005, wall_time_s=1.0, warnings=0,
        stopped="" if completed else "max_iterations",
    )  # fmt: skip


def test_compare_ratio_wins_and_target() -> None:
    """The ratio is of mean distances; wins are paired by seed; the target is ratio <= 0.9."""
    rows = [_row("ip", 0, 90.0), _row("ip", 1, 110.0)]
    rows += [_row("incremental", 0, 100.0), _row("incremental", 1, 140.0)]
    (got,) = compare(rows)
    assert got["ratio_ip_incremental"] == pytest.approx(200.0 / 240.0)
    assert got["ip_wins"] == "2/2"
    assert got["target_met"] is True
    assert got["all_completed"] is True
    (worse,) = compare([*rows[:1], _row("ip", 1, 150.0, completed=False), *rows[2:]])
    assert worse["target_met"] is False
    assert worse["all_completed"] is False


def test_parse_counts_rejects_an_empty_range() -> None:
    """parse_counts says which range is empty and how to write it."""
    with pytest.raises(ExperimentError, match=r"give the smaller number first \(2\.\.8\)"):
        parse_counts("8..2", "--ugv")


def test_a_failed_run_is_a_row() -> None:
    """A run that raises becomes a row with stopped "error" and the reason, not a crash."""
    row = run_one(RunSpec(world="atlantis", ugvs=1, mavs=0, allocator="ip", seed=0)).row
    assert (row.stopped, row.completed, row.iterations) == ("error", False, 0)
    assert row.error.startswith("MapError: unknown world 'atlantis'")
    assert "(at " in row.error
