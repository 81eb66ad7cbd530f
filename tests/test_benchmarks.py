"""The benchmarks as a user runs them: every script starts and prints its help, and a count or
a time that cannot be is refused by argparse, naming the flag (it used to crash in an empty
median or deep in a solver)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BENCHMARKS = REPO / "benchmarks"
SCRIPTS = sorted(p.name for p in BENCHMARKS.glob("bench_*.py") if p.name != "bench_args.py")


def _run(script: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(BENCHMARKS / script), *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


@pytest.mark.parametrize("script", SCRIPTS)
def test_every_benchmark_prints_its_help(script: str) -> None:
    done = _run(script, "--help")
    assert done.returncode == 0, done.stderr
    assert "usage:" in done.stdout


@pytest.mark.parametrize(
    ("script", "flag", "value", "expected"),
    [
        ("bench_teams.py", "--iterations", "0", "expected an integer >= 1, got '0'"),
        ("bench_team_mode.py", "--iterations", "-3", "expected an integer >= 1, got '-3'"),
        ("bench_explore.py", "--seed", "-1", "expected an integer >= 0, got '-1'"),
        ("bench_explore.py", "--ugv", "two", "expected an integer >= 1, got 'two'"),
        ("bench_gtsp.py", "--time", "-5", "expected a finite number > 0, got '-5'"),
        ("bench_memory.py", "--timeout-s", "nan", "expected a finite number > 0, got 'nan'"),
        ("bench_watchman.py", "--own-limit", "soon", "expected a number > 0, got 'soon'"),
        ("bench_teams.py", "--sight-m", "0", "expected a number > 0 or inf, got '0'"),
    ],
)
def test_a_count_or_time_that_cannot_be_is_refused(
    script: str, flag: str, value: str, expected: str
) -> None:
    done = _run(script, flag, value)
    assert done.returncode == 2
    assert f"argument {flag}: {expected}" in done.stderr
    assert "Traceback" not in done.stderr


def test_every_count_flag_is_checked() -> None:
    """No benchmark takes a bare ``type=int`` or ``type=float`` any more."""
    bare = [
        f"{name}: {line.strip()}"
        for name in SCRIPTS
        for line in (BENCHMARKS / name).read_text().splitlines()
        if "type=int" in line or "type=float" in line
    ]
    assert bare == []


def test_every_benchmark_is_listed_in_the_readme() -> None:
    readme = (REPO / "README.md").read_text()
    missing = [name for name in SCRIPTS if f"python benchmarks/{name}" not in readme]
    assert missing == []
