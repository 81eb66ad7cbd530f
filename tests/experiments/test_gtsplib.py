"""Tests of ``tandem-sim experiment gtsplib`` (every GTSPLIB file of a folder, both solvers)."""

from __future__ import annotations

import argparse
import csv
import shutil
from pathlib import Path

import pytest

from cli.experiment_gtsplib import register, run
from experiments.errors import ExperimentError
from experiments.gtsplib import best_known, report, run_gtsplib

DATA = Path(__file__).resolve().parents[1] / "data" / "gtsp"


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """Two small GTSPLIB files (one asymmetric) and the values.csv rows for them."""
    src = tmp_path / "gtsp"
    src.mkdir()
    for name in ("3burma14", "7ftv33"):
        shutil.copy(DATA / f"{name}.gtsp", src)
    (src / "values.csv").write_text("instance,value\n3burma14,1805\n7ftv33,476\n")
    return src


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    return parser.parse_args(["gtsplib", *argv])


def test_rows_give_best_known_gap_and_proof(folder: Path) -> None:
    """Each instance gets a heuristic and an exact row; the exact one is proven at 0 gap."""
    heuristic = run_gtsplib(folder, 2.0, solvers=("heuristic",))
    # The exact solver stops at its proof (about 2.5 s for 7ftv33 on 2 idle cores); the long
    # limit only keeps a loaded machine from turning this into a timing test.
    exact = run_gtsplib(folder, 120.0, solvers=("exact",))
    rows = [row for pair in zip(heuristic, exact, strict=True) for row in pair]
    assert [(r.instance, r.solver) for r in rows] == [
        ("3burma14", "heuristic"),
        ("3burma14", "exact"),
        ("7ftv33", "heuristic"),
        ("7ftv33", "exact"),
    ]
    for r in rows:
        assert r.tour == r.best_known
        assert r.gap_pct == 0.0
        assert 0 <= r.time_to_best_s <= r.solve_time_s
    assert all(r.proven for r in exact)
    assert rows[0].produced_by == "pyvrp"
    assert "heuristic: mean gap 0.000%" in report(rows)


def test_command_writes_the_csv(folder: Path, tmp_path: Path) -> None:
    """The command writes gtsplib.csv with one row per instance and solver."""
    out = tmp_path / "out"
    assert run(_parse([str(folder), "--out", str(out), "--time-limit", "1"])) == 0
    with (out / "gtsplib.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4
    assert {r["solver"] for r in rows} == {"heuristic", "exact"}
    assert all(float(r["gap_pct"]) == 0.0 for r in rows)


def test_missing_folder_is_a_user_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A folder that does not exist ends with exit 2 and a message naming it."""
    code = run(_parse([str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")]))
    assert code == 2
    assert "nowhere is not a folder" in capsys.readouterr().err


def test_empty_folder_is_rejected(tmp_path: Path) -> None:
    """A folder without .gtsp files is refused with a specific error."""
    with pytest.raises(ExperimentError, match=r"no \.gtsp file"):
        run_gtsplib(tmp_path, 1.0)


def test_bad_time_limit_is_rejected(folder: Path) -> None:
    """A time limit <= 0 is refused before any solve."""
    with pytest.raises(ExperimentError, match="time limit"):
        run_gtsplib(folder, 0.0)


def test_bad_values_file_is_rejected(folder: Path) -> None:
    """A non-numeric best known value names the file and row."""
    (folder / "values.csv").write_text("instance,value\n3burma14,abc\n")
    with pytest.raises(ExperimentError, match="row 2"):
        best_known(folder)


def test_broken_gtsp_file_is_an_experiment_error(folder: Path) -> None:
    """A file that is not GTSPLIB is reported as an experiment error, not a traceback."""
    (folder / "broken.gtsp").write_text("NAME : broken\n")
    with pytest.raises(ExperimentError):
        run_gtsplib(folder, 1.0)


def test_without_values_the_gap_is_nan(folder: Path) -> None:
    """Without values.csv the rows carry no best known value and no gap."""
    (folder / "values.csv").unlink()
    (folder / "7ftv33.gtsp").unlink()
    rows = run_gtsplib(folder, 0.5, solvers=("heuristic",))
    assert len(rows) == 1
    assert rows[0].best_known != rows[0].best_known  # NaN
    assert rows[0].tour == 1805


def test_the_default_folder_ships_with_the_package() -> None:
    """`tandem-sim experiment gtsplib` with no folder uses files installed with tandem (a
    plain install has no tests/data): the same instances and values as the tests' copy."""
    from pathlib import Path

    from cli.experiment_gtsplib import DATA

    tests_copy = Path(__file__).resolve().parents[1] / "data" / "gtsp"
    shipped = sorted(p.name for p in DATA.glob("*.gtsp"))
    assert shipped == sorted(p.name for p in tests_copy.glob("*.gtsp"))
    for name in [*shipped, "values.csv"]:
        assert (DATA / name).read_bytes() == (tests_copy / name).read_bytes()
    assert "experiments" in DATA.parts and "tests" not in DATA.parts
