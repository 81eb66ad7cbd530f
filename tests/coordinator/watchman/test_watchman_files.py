"""Problem files and GTSPLIB files: parsing, distances, solving, and clear errors."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from coordinator.errors import ProblemFileError
from coordinator.watchman import (
    GridEnvironment,
    MilpSolver,
    PolygonEnvironment,
    RoutingSolver,
    check_solution,
    load_problem,
    read_gtsplib,
)
from coordinator.watchman.gtsplib import tsplib_distances

REPO = Path(__file__).resolve().parents[3]
EXAMPLES = REPO / "examples" / "watchman"
GTSP = REPO / "tests" / "data" / "gtsp"  # GTSPLIB, with its provenance in SOURCES.md


def _table() -> dict[str, dict[str, str]]:
    with (GTSP / "values.csv").open() as fh:
        return {row["instance"]: row for row in csv.DictReader(fh)}


def _optima() -> dict[str, int]:
    return {name: int(row["value"]) for name, row in _table().items()}


def test_example_polygon_file_loads() -> None:
    """The polygon example parses into 63 grid viewpoints, 8 targets, 3 depots."""
    p = load_problem(EXAMPLES / "room.yaml")
    assert isinstance(p.environment, PolygonEnvironment)
    assert (len(p.viewpoints), len(p.targets), len(p.depots)) == (63, 8, 3)


def test_example_grid_file_loads() -> None:
    """The occupancy-grid example parses with headings and a limited field of view."""
    p = load_problem(EXAMPLES / "corridor_grid.yaml")
    assert isinstance(p.environment, GridEnvironment)
    assert p.viewpoints[1].heading_rad == pytest.approx(-np.pi / 2)


def test_json_file_loads() -> None:
    """JSON problem files are accepted too."""
    assert load_problem(EXAMPLES / "tiny.json").finish_depot == (2.0, 0.2)


BASE = """
environment: {polygon: {outer: [[0, 0], [4, 0], [4, 4], [0, 4]]}}
viewpoints: [[1, 1]]
targets: [[2, 2]]
depots: [[0.5, 0.5]]
"""


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (BASE.replace("targets: [[2, 2]]", "targets: [[2, .nan]]"), "NaN"),
        (BASE.replace("depots: [[0.5, 0.5]]", ""), "needs 'depots'"),
        (BASE + "colour: red\n", "unknown keys"),
        (BASE.replace("[[1, 1]]", "[[1, 1, 1]]"), "point"),
        ("environment: {polygon: {outer: [[0, 0], [4, 0]", "not valid YAML"),
        (BASE.replace("depots: [[0.5, 0.5]]", "depots: [[9, 9]]"), "depot 0"),
        (
            BASE.replace(
                "{polygon: {outer: [[0, 0], [4, 0], [4, 4], [0, 4]]}}",
                "{grid: {resolution_m: 1, cells: [[0, 0], [0]]}}",
            ),
            "rows must all have",
        ),
        (BASE.replace("targets: [[2, 2]]", "targets: [[2, 1" + "0" * 400 + "]]"), "too large"),
    ],
)
def test_bad_problem_file_gives_specific_error(tmp_path: Path, text: str, match: str) -> None:
    """Malformed files raise ProblemFileError naming the problem."""
    path = tmp_path / "p.yaml"
    path.write_text(text)
    with pytest.raises(ProblemFileError, match=match):
        load_problem(path)


def test_tsplib_euclidean_rounds_to_nearest() -> None:
    """EUC_2D is the nearest integer of the Euclidean distance."""
    d = tsplib_distances("EUC_2D", np.array([[0.0, 0.0], [1.0, 1.0], [3.0, 4.0]]))
    assert d[0, 1] == 1 and d[0, 2] == 5 and d[1, 2] == 4  # 1.414, 5, 3.606


def test_tsplib_att_rounds_up_pseudo_euclidean() -> None:
    """ATT distance: ceil-like rounding of sqrt((dx²+dy²)/10)."""
    d = tsplib_distances("ATT", np.array([[0.0, 0.0], [10.0, 0.0]]))
    assert d[0, 1] == 4  # sqrt(10) = 3.16 -> 3 < 3.16 -> 4


def test_gtsplib_files_match_their_headers() -> None:
    """Every GTSPLIB file parses with the vertex and set counts of values.csv."""
    for name, row in _table().items():
        lib = read_gtsplib(GTSP / f"{name}.gtsp")
        assert lib.instance.n == int(row["nodes"])
        assert len(lib.instance.clusters) == int(row["sets"])
        assert lib.edge_weight_type == row["edge_weight_type"]


@pytest.mark.parametrize("name", ["3burma14", "7ftv33"])
def test_exact_solver_reaches_gtsplib_optimum(name: str) -> None:
    """On small GTSPLIB instances the MILP proves the published optimum."""
    opt = _optima()[name]
    lib = read_gtsplib(GTSP / f"{name}.gtsp")
    sol = MilpSolver(time_limit_s=30).solve(lib.instance)
    check_solution(lib.instance, sol.routes, sol.finishes)
    assert sol.proven_optimal
    assert sol.cost == opt


def test_heuristic_never_below_gtsplib_optimum() -> None:
    """The heuristic on 11eil51 is feasible and never below the optimum."""
    opt = _optima()["11eil51"]
    lib = read_gtsplib(GTSP / "11eil51.gtsp")
    sol = RoutingSolver(time_limit_s=0.5).solve(lib.instance)
    check_solution(lib.instance, sol.routes, sol.finishes)
    assert sol.cost >= opt
    assert sol.rounding_error_bound == 0.0  # integer TSPLIB costs are used exactly


GOOD_GTSP = """NAME: t
TYPE: GTSP
DIMENSION: 3
GTSP_SETS: 2
EDGE_WEIGHT_TYPE: EUC_2D
NODE_COORD_SECTION
1 0 0
2 3 4
3 6 8
GTSP_SET_SECTION
1 1 -1
2 2 3 -1
EOF
"""


def test_small_gtsplib_text_parses(tmp_path: Path) -> None:
    """A well-formed file (with 'KEY: v' headers) parses into disjoint 0-based sets."""
    path = tmp_path / "t.gtsp"
    path.write_text(GOOD_GTSP)
    lib = read_gtsplib(path)
    assert lib.instance.clusters == ((0,), (1, 2))
    assert lib.instance.distance[0, 2] == 10


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("2 2 3 -1\n", "", "1 sets, expected 2"),
        ("3 6 8\n", "3 6 nan\n", "not finite"),
        ("3 6 8\n", "", "2 rows, expected 3"),
        ("EUC_2D", "MAN_3D", "not supported"),
        ("2 2 3 -1", "2 2 9 -1", "outside"),
        ("2 2 3 -1", "2 1 3 -1", "overlap"),
        ("2 3 4\n", "1 3 4\n", "node id 1 has two coordinate rows"),
        ("DIMENSION: 3", "DIMENSION: 3.5", "not an integer"),
        ("2 2 3 -1", "2 2.5 3 -1", "not an integer"),
    ],
)
def test_bad_gtsplib_gives_specific_error(tmp_path: Path, old: str, new: str, match: str) -> None:
    """Truncated or inconsistent GTSPLIB files raise ProblemFileError."""
    path = tmp_path / "bad.gtsp"
    path.write_text(GOOD_GTSP.replace(old, new))
    with pytest.raises(ProblemFileError, match=match):
        read_gtsplib(path)


def test_binary_gtsplib_file_gives_specific_error(tmp_path: Path) -> None:
    """A file that is not UTF-8 text raises ProblemFileError, not a decoding traceback."""
    path = tmp_path / "bad.gtsp"
    path.write_bytes(b"NAME : x\n\xff\xfe\x00")
    with pytest.raises(ProblemFileError, match="not a text file"):
        read_gtsplib(path)


def test_binary_problem_file_gives_specific_error(tmp_path: Path) -> None:
    """A problem file that is not UTF-8 text raises ProblemFileError."""
    path = tmp_path / "bad.yaml"
    path.write_bytes(b"\xff\xfe garbage\x00")
    with pytest.raises(ProblemFileError, match="not a UTF-8 text file"):
        load_problem(path)
