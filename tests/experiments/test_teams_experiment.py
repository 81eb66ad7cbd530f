"""Tests of ``tandem-sim experiment teams`` (Dewan et al. 2013 Fig. 5)."""

from __future__ import annotations

import dataclasses
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from cli.sim import main
from coordinator.services.run_result import RunResult
from experiments.errors import ExperimentError
from experiments.teams_config import MODES, TeamsConfig
from experiments.teams_rows import IterationRow, RunRow
from experiments.teams_run import team_counts
from protocol.grid import GridGeometry
from tests.experiments.sweep_cli import PNG, assert_user_error, read_csv

PROG = "tandem-sim experiment teams: error:"


@pytest.fixture(scope="module")
def out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One --quick sweep through the whole command (two worker processes), shared below."""
    folder = tmp_path_factory.mktemp("teams-experiment")
    argv = ["experiment", "teams", "--quick", "--jobs", "2", "--no-progress"]
    assert main([*argv, "--out", str(folder)]) == 0
    return folder


def test_runs_csv_has_the_fields_and_one_row_per_mode(out: Path) -> None:
    """teams_runs.csv: the RunRow fields as columns, one completed run per mode."""
    rows = read_csv(out / "teams_runs.csv")
    assert list(rows[0]) == [f.name for f in dataclasses.fields(RunRow)]
    assert [r["mode"] for r in rows] == list(MODES)
    assert all(r["completed"] == "True" and r["stopped"] == "" for r in rows)
    settings = {r["mode"]: (r["teams"], r["comm"], r["team_split_m"]) for r in rows}
    assert settings["centralized"] == ("off", "ideal", "20.0")
    assert settings["teams"] == ("auto", "ideal", "20.0")
    assert settings["teams-loss"] == ("auto", "range:10.0,loss:0.1", "10.0")


def test_iterations_csv_matches_runs(out: Path) -> None:
    """teams_iterations.csv: one row per iteration of every run, with its team count."""
    runs = read_csv(out / "teams_runs.csv")
    its = read_csv(out / "teams_iterations.csv")
    assert list(its[0]) == [f.name for f in dataclasses.fields(IterationRow)]
    per_mode = Counter(i["mode"] for i in its)
    for r in runs:
        assert per_mode[r["mode"]] == int(r["iterations"])
    assert {i["team_count"] for i in its if i["mode"] == "centralized"} == {"1"}
    assert all(1 <= int(i["team_count"]) <= 2 for i in its)


def test_ideal_comm_drops_nothing(out: Path) -> None:
    """Only the lossy mode's comm model drops messages."""
    dropped = {r["mode"]: int(r["messages_dropped"]) for r in read_csv(out / "teams_runs.csv")}
    assert dropped["centralized"] == dropped["teams"] == 0
    assert dropped["teams-loss"] > 0


def test_compare_csv_has_the_ratios(out: Path) -> None:
    """teams_compare.csv: distance and time ratios of each team mode to centralized."""
    (row,) = read_csv(out / "teams_compare.csv")
    for mode in ("teams", "teams-loss"):
        assert float(row[f"{mode}_distance_ratio"]) == pytest.approx(
            float(row[f"{mode}_m"]) / float(row["centralized_m"])
        )
        assert float(row[f"{mode}_time_ratio"]) == pytest.approx(
            float(row[f"{mode}_alloc_s"]) / float(row["centralized_alloc_s"])
        )


def test_plots_written(out: Path) -> None:
    """Fig. 5(a), 5(b) and the per-iteration picture are PNG files."""
    for name in ("distance.png", "time.png", "time_per_iteration.png"):
        assert (out / name).read_bytes()[:8] == PNG


def _result(iterations: int, teams: list[dict[str, object]]) -> RunResult:
    return RunResult(
        completed=True, iterations=iterations, agents={},
        cells=np.zeros((2, 2), dtype=np.int8),
        geometry=GridGeometry(width=2, height=2, resolution_m=0.1),
        iteration_times_s=[], allocation_times_s=[], rejected=Counter(), wall_time_s=0.0,
        frontier_cells=np.zeros((0, 2), dtype=np.int64), teams=teams,
    )  # fmt: skip


def test_team_counts_follow_the_recorded_teams() -> None:
    """One count per iteration; an iteration without a record keeps the previous count."""
    teams: list[dict[str, object]] = [{"iteration": 0, "k": 1}, {"iteration": 2, "k": 3}]
    assert team_counts(_result(4, teams)) == [1, 1, 3, 3]
    assert team_counts(_result(2, [])) == [1, 1]


def test_specs_cover_every_setting_and_mode() -> None:
    """The sweep runs every world x UGV count x seed x mode once."""
    cfg = TeamsConfig(worlds=("corridor",), ugvs=(2, 3), runs=2, jobs=1)
    got = {(s.ugvs, s.seed, s.mode) for s in cfg.specs()}
    assert got == {(u, s, m) for u in (2, 3) for s in (0, 1) for m in MODES}
    assert len(cfg.specs()) == len(got)


def test_ideal_lossy_comm_is_refused() -> None:
    """A 'lossy' comm that drops nothing would make teams-loss a copy of teams."""
    with pytest.raises(ExperimentError, match="drops nothing"):
        TeamsConfig(worlds=("corridor",), ugvs=(2,), lossy_comm="ideal")


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--ugv", "0"], "must be >= 1"),
        (["--modes", "teams,gossip"], "unknown mode(s) ['gossip']"),
        (["--team-count", "off"], "team count 'off' is the centralized mode"),
        (["--team-count", "many"], "team count: teams must be 'off', 'auto' or a number"),
        (["--lossy-comm", "speed:3"], "lossy comm:"),
        (["--lossy-comm", "ideal"], "drops nothing"),
        (["--team-split-m", "-1"], "team_split_m must be a finite number > 0, got -1.0"),
        (["--report-timeout-s", "0"], "report_timeout_s must be a finite number > 0"),
        (["--allocator", "magic"], "unknown allocator 'magic'"),
        (["--worlds", "atlantis"], "unknown world(s) ['atlantis']"),
        (["--runs", "0"], "runs must be >= 1, got 0"),
    ],
)
def test_bad_argument_is_a_user_error(
    flags: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A bad flag exits 2 with the command's error line and writes nothing."""
    argv = ["experiment", "teams", "--worlds", "corridor", "--ugv", "2", "--runs", "1"]
    assert_user_error([*argv, *flags], tmp_path / "o", PROG, message, capsys)
