"""The ``watchman`` sub-command: JSON output for problem files and GTSPLIB instances."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from cli import watchman as watchman_cmd
from coordinator.watchman import SOLVERS

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples" / "watchman"
GTSP = REPO / "tests" / "data" / "gtsp"  # GTSPLIB, with its provenance in SOURCES.md
FIELDS = {"tours", "total_length", "seen_targets", "proven_optimal", "gap", "solve_time_s"}


def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    watchman_cmd.register(parser.add_subparsers())
    args = parser.parse_args(argv)
    code: int = args.func(args)
    return code


@pytest.mark.parametrize("depots", ["same", "same-finish", "interchangeable", "own"])
def test_problem_file_writes_required_fields(tmp_path: Path, depots: str) -> None:
    """Every depot mode writes the interface fields; tours see every target."""
    out = tmp_path / "out.json"
    argv = ["watchman", str(EXAMPLES / "tiny.json"), "--robots", "2", "--depots", depots]
    assert _run([*argv, "--solver", "exact", "--time-limit", "10", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert set(data) >= FIELDS
    assert len(data["tours"]) == 2
    assert data["seen_targets"] == [0, 1, 2]
    assert data["proven_optimal"] is True and data["gap"] == 0.0


def test_heuristic_solver_runs(tmp_path: Path) -> None:
    """The heuristic path writes a feasible tour set for the grid example."""
    out = tmp_path / "out.json"
    argv = ["watchman", str(EXAMPLES / "corridor_grid.yaml"), "--solver", "heuristic"]
    assert _run([*argv, "--time-limit", "0.2", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["seen_targets"] == [0, 1, 2]


def test_gtsplib_tour_uses_one_based_ids(tmp_path: Path) -> None:
    """For a .gtsp file the one tour holds 1-based vertex ids and the TSPLIB length."""
    path = GTSP / "3burma14.gtsp"
    out = tmp_path / "out.json"
    assert _run(["watchman", str(path), "--solver", "exact", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["total_length"] == 1805
    assert len(data["tours"]) == 1 and all(1 <= v <= 14 for v in data["tours"][0])


def test_bad_file_exits_with_code_2(tmp_path: Path) -> None:
    """A problem file with an error gives exit code 2 and no output."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("targets: []\n")
    out = tmp_path / "out.json"
    assert _run(["watchman", str(bad), "--json", str(out)]) == 2
    assert not out.exists()


def test_unwritable_output_exits_with_code_2(tmp_path: Path) -> None:
    """An output path in a missing directory gives exit code 2, not a traceback."""
    out = tmp_path / "missing" / "out.json"
    argv = ["watchman", str(EXAMPLES / "tiny.json"), "--solver", "heuristic"]
    assert _run([*argv, "--time-limit", "0.2", "--json", str(out)]) == 2


def test_gtsplib_with_several_robots_exits_with_code_2(tmp_path: Path) -> None:
    """GTSPLIB instances are single-tour: --robots 3 is refused, not silently ignored."""
    gtsp = tmp_path / "t.gtsp"
    gtsp.write_text(
        "NAME: t\nDIMENSION: 2\nGTSP_SETS: 2\nEDGE_WEIGHT_TYPE: EUC_2D\n"
        "NODE_COORD_SECTION\n1 0 0\n2 3 4\nGTSP_SET_SECTION\n1 1 -1\n2 2 -1\nEOF\n"
    )
    assert _run(["watchman", str(gtsp), "--json", str(tmp_path / "one.json")]) == 0
    out = tmp_path / "out.json"
    assert _run(["watchman", str(gtsp), "--robots", "3", "--json", str(out)]) == 2
    assert not out.exists()


def test_solver_choices_are_the_registry() -> None:
    """``--solver`` offers exactly the registry's solvers, in the registry's order."""
    parser = argparse.ArgumentParser()
    watchman_cmd.register(parser.add_subparsers())
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    solver = next(a for a in sub.choices["watchman"]._actions if a.dest == "solver")
    assert list(solver.choices or ()) == list(SOLVERS)


def test_brute_force_solver_matches_exact(tmp_path: Path) -> None:
    """The registry's oracle runs from the command line and agrees with the exact solver."""
    lengths = []
    for solver in ("brute-force", "exact"):
        out = tmp_path / f"{solver}.json"
        argv = ["watchman", str(EXAMPLES / "tiny.json"), "--robots", "2", "--solver", solver]
        assert _run([*argv, "--time-limit", "10", "--json", str(out)]) == 0
        lengths.append(json.loads(out.read_text())["total_length"])
    assert lengths[0] == pytest.approx(lengths[1], abs=1e-9)
