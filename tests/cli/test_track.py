"""The ``track`` sub-command: outputs, p2p reproducing the centralized local run, flags."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import pytest

from cli.track import register, run


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    return parser.parse_args(argv)


SMALL = ["track", "--robots", "4", "--targets", "10", "--steps", "4", "--area-m", "40"]


def _tracked(out: Path) -> list[tuple[str, str]]:
    with open(out / "steps.csv", encoding="utf-8") as fh:
        return [(r["tracked"], r["predicted_covered"]) for r in csv.DictReader(fh)]


def test_track_writes_csv_summary_and_plot(tmp_path: Path) -> None:
    """A greedy run writes steps.csv, summary.json and tracked.png with one row per step."""
    out = tmp_path / "g"
    assert run(_parse([*SMALL, "--algorithm", "greedy", "--out", str(out)])) == 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["steps"] == 4 and 0 <= doc["tracked_min"] <= doc["tracked_max"] <= 10
    assert len(_tracked(out)) == 4
    assert (out / "tracked.png").stat().st_size > 0


def test_p2p_run_reproduces_the_local_run(tmp_path: Path, endpoint: str) -> None:
    """With one seed, peer-to-peer and centralized local give identical step records."""
    common = [*SMALL, "--h", "1", "--motion", "plume", "--fov", "circle", "--seed", "3"]
    assert run(_parse([*common, "--algorithm", "local", "--out", str(tmp_path / "l")])) == 0
    p2p = [*common, "--algorithm", "p2p", "--listen", endpoint, "--out", str(tmp_path / "p")]
    assert run(_parse(p2p)) == 0
    assert _tracked(tmp_path / "l") == _tracked(tmp_path / "p")
    doc = json.loads((tmp_path / "p" / "summary.json").read_text())
    assert doc["rounds_per_step"] == 3
    assert doc["bytes_sent_per_step"] > 0


def test_endpoint_is_a_deprecated_spelling_of_listen(capsys: pytest.CaptureFixture[str]) -> None:
    """--endpoint still sets the router endpoint and says to use --listen."""
    args = _parse([*SMALL, "--endpoint", "tcp/127.0.0.1:7999"])
    assert args.listen == "tcp/127.0.0.1:7999"
    assert "--endpoint is deprecated; use --listen" in capsys.readouterr().err
    assert _parse([*SMALL, "-l", "tcp/127.0.0.1:7998"]).listen == "tcp/127.0.0.1:7998"


def test_bad_scenario_exits_with_code_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A zero field of view is reported the argparse way and exits with code 2."""
    assert run(_parse([*SMALL, "--fov-size-m", "0", "--out", str(tmp_path)])) == 2
    assert "track: error: fov_size_m must be finite and > 0" in capsys.readouterr().err


def test_unwritable_out_exits_with_code_2_before_running(tmp_path: Path) -> None:
    """An --out that is a file is refused before the run starts."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert run(_parse([*SMALL, "--algorithm", "greedy", "--out", str(blocker)])) == 2
