"""The track-solve sub-command."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from cli.track_solve import register, run
from coordinator.tracking.readers import write_problem
from tests.coordinator.tracking.helpers import small


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    return parser.parse_args(argv)


@pytest.mark.parametrize("algorithm", ["optimal", "local", "greedy", "random", "lp"])
def test_summary_has_the_interface_fields(tmp_path: Path, algorithm: str) -> None:
    """Every algorithm writes the six summary fields with a primitive per robot."""
    prob = small(4, weighted=True)
    f = tmp_path / "p.json"
    write_problem(prob, f)
    out = tmp_path / "s.json"
    args = _parse(["track-solve", str(f), "--algorithm", algorithm, "--json", str(out)])
    assert run(args) == 0
    doc = json.loads(out.read_text())
    assert set(doc) == {
        "covered",
        "objective",
        "chosen",
        "solve_time_s",
        "rounds",
        "proven_optimal",
    }
    assert sorted(int(k) for k in doc["chosen"]) == [r.robot_id for r in prob.robots]
    assert doc["proven_optimal"] == (algorithm == "optimal")


def test_bad_file_returns_error_code(tmp_path: Path) -> None:
    """A truncated file exits with code 2 and writes nothing."""
    f = tmp_path / "bad.txt"
    f.write_text("3\n2\n")
    out = tmp_path / "s.json"
    assert run(_parse(["track-solve", str(f), "--json", str(out)])) == 2
    assert not out.exists()
