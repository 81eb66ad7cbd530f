"""Fig. 3.4 experiment: per-instance optimality, the authors' values, the h sweep, the CLI."""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import pytest

from cli.experiment_tracking import register, run
from coordinator.tracking.registry import SOLVERS
from experiments.data import SATA_DATA
from experiments.errors import ExperimentError
from experiments.tracking import ExperimentConfig, run_cover, run_h_sweep, summarise
from experiments.tracking_reference import authors_reported

TINY = ExperimentConfig(source="generated", robots=(3, 5), targets=(8,), degrees=(2,), instances=3)


def test_optimal_covers_at_least_every_other_algorithm() -> None:
    """On every instance the optimum covers at least local, greedy and random."""
    rows = run_cover(TINY)
    assert len(rows) == 2 * 3 * 4
    best = {(r.robots, r.instance): r.covered for r in rows if r.algorithm == "optimal"}
    assert all(r.covered <= best[(r.robots, r.instance)] for r in rows)


def test_summary_is_min_mean_max_over_instances() -> None:
    """Each summary line holds n instances with min <= mean <= max."""
    summary = summarise(run_cover(TINY))
    assert len(summary) == 2 * 4
    for s in summary:
        assert s["n"] == 3
        assert float(s["covered_min"]) <= float(s["covered_mean"]) <= float(s["covered_max"])


def test_optimum_matches_the_authors_cplex_results() -> None:
    """On the authors' files our optimum equals their CPLEX optimum instance by instance."""
    cfg = ExperimentConfig(
        source="authors",
        robots=(4, 8),
        degrees=(2, 4),
        instances=3,
        algorithms=("optimal",),
        data_dir=SATA_DATA,
    )
    ours = {(r.degree, r.robots, r.instance): r.covered for r in run_cover(cfg)}
    theirs = {
        (r.degree, r.robots, r.instance): r.covered
        for r in authors_reported(cfg)
        if r.algorithm == "authors-optimal"
    }
    assert ours == theirs and len(ours) == 12


def test_authors_rows_are_nan_where_the_authors_report_nothing() -> None:
    """Reported rows carry the authors' numbers, and NaN (never 0) for what they do not give."""
    cfg = ExperimentConfig(
        source="authors", robots=(4,), degrees=(2,), instances=2, data_dir=SATA_DATA
    )
    rows = authors_reported(cfg)
    assert [(r.instance, r.algorithm) for r in rows] == [
        (1, "authors-optimal"),
        (1, "authors-local"),
        (2, "authors-optimal"),
        (2, "authors-local"),
    ]
    first_optimal, first_local = rows[0], rows[1]
    assert (first_optimal.covered, first_local.covered) == (41, 34)  # t50_results.csv line 2
    assert first_optimal.solve_time_s == 0.465042  # the authors' CPLEX time
    assert math.isnan(first_local.solve_time_s)
    assert all(math.isnan(r.rounds) for r in rows)


def test_command_writes_nan_for_unreported_authors_values(tmp_path: Path) -> None:
    """In fig34_authors.csv our rows hold measurements and the authors' rows NaN or theirs."""
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    argv = ["tracking", "--source", "authors", "--robots", "4", "--degrees", "2"]
    argv += ["--instances", "1", "--h-values", "", "--out", str(tmp_path)]
    assert run(parser.parse_args(argv)) == 0
    with open(tmp_path / "fig34_authors.csv", encoding="utf-8") as fh:
        rows = {r["algorithm"]: r for r in csv.DictReader(fh)}
    assert rows["authors-local"]["solve_time_s"] == rows["authors-local"]["rounds"] == "nan"
    assert rows["authors-optimal"]["rounds"] == "nan"
    assert float(rows["authors-optimal"]["solve_time_s"]) == 0.465042
    assert rows["local"]["rounds"] == "6" and float(rows["local"]["solve_time_s"]) > 0


def test_every_registered_solver_can_run_the_experiment() -> None:
    """The experiment accepts every name of the solver registry."""
    cfg = ExperimentConfig(
        robots=(3,), targets=(6,), degrees=(2,), instances=1, algorithms=tuple(SOLVERS)
    )
    assert sorted({r.algorithm for r in run_cover(cfg)}) == sorted(SOLVERS)


def test_h_sweep_rounds_are_three_per_layer() -> None:
    """Every h-sweep row uses 3h rounds, a view share in (0, 1] and local <= optimal."""
    rows = run_h_sweep(TINY, (1, 2), targets=8, degree=2, robots=5)
    assert len(rows) == 6
    for r in rows:
        assert r.rounds == 3 * r.h
        assert 0 < r.view_share <= 1
        assert r.local_covered <= r.optimal_covered


def test_missing_authors_instance_is_named() -> None:
    """A setting the benchmark does not have is refused with a clear message."""
    cfg = ExperimentConfig(source="authors", robots=(5,), degrees=(2,), data_dir=Path("nowhere"))
    with pytest.raises(ExperimentError, match="no authors' instance"):
        run_cover(cfg)


def test_malformed_results_file_is_refused(tmp_path: Path) -> None:
    """A results CSV with a non-numeric count names the line."""
    (tmp_path / "t50_results.csv").write_text(
        "targets,degree,robots,instance_index,optimal_covered,local_covered,cplex_time_s\n"
        "50,2,4,1,forty,34,0.4\n"
    )
    cfg = ExperimentConfig(source="authors", robots=(4,), degrees=(2,), data_dir=tmp_path)
    with pytest.raises(ExperimentError, match="line 2"):
        authors_reported(cfg)


def test_command_writes_csv_and_png(tmp_path: Path) -> None:
    """The generated source and the h sweep write their CSV and PNG files."""
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    argv = ["tracking", "--source", "generated", "--robots", "3,4", "--targets", "6"]
    argv += ["--degrees", "2", "--instances", "2", "--h-values", "1,2", "--h-setting", "6,2,3"]
    assert run(parser.parse_args([*argv, "--out", str(tmp_path)])) == 0
    for name in ("fig34_generated.csv", "fig34_generated_summary.csv", "h_sweep.csv"):
        with open(tmp_path / name, encoding="utf-8") as fh:
            assert list(csv.DictReader(fh))
    assert (tmp_path / "fig34_generated.png").stat().st_size > 0
    assert (tmp_path / "h_sweep.png").stat().st_size > 0


def test_bad_h_setting_is_refused_before_running(tmp_path: Path) -> None:
    """An --h-setting without three values exits with code 2 and writes nothing."""
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    argv = ["tracking", "--source", "generated", "--h-setting", "10,2"]
    assert run(parser.parse_args([*argv, "--out", str(tmp_path / "o")])) == 2
    assert not (tmp_path / "o").exists()
