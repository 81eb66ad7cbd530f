"""``tandem-sim watchman`` names the solver that found the tour, and when."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cli import watchman as watchman_cmd

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples" / "watchman"
GTSP = REPO / "tests" / "data" / "gtsp"


def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    watchman_cmd.register(parser.add_subparsers())
    args = parser.parse_args(argv)
    code: int = args.func(args)
    return code


def test_gtsplib_json_names_the_tour_finder(tmp_path: Path) -> None:
    """The exact solver's JSON names its warm start as the tour's finder, with a time."""
    out = tmp_path / "out.json"
    argv = ["watchman", str(GTSP / "11eil51.gtsp"), "--solver", "exact", "--time-limit", "10"]
    assert _run([*argv, "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["solver"] == "milp-sym"
    assert data["found_by"].startswith(("pyvrp", "ortools", "milp"))
    assert 0 <= data["time_to_best_s"] <= data["solve_time_s"] <= data["wall_time_s"]


def test_problem_file_json_names_the_tour_finder(tmp_path: Path) -> None:
    """A problem file's JSON carries ``found_by`` and a time to best within the solve."""
    out = tmp_path / "out.json"
    argv = ["watchman", str(EXAMPLES / "tiny.json"), "--solver", "heuristic"]
    assert _run([*argv, "--time-limit", "1", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["found_by"] == data["solver"]
    assert 0 <= data["time_to_best_s"] <= data["solve_time_s"] <= data["wall_time_s"]
