"""The sweep skeleton the exploration experiments share: grid, checks, pool, parsers."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import time
from types import SimpleNamespace
from typing import Any

import pytest

from experiments.errors import ExperimentError
from experiments.sweep import check_choices, grid, run_sweep
from experiments.sweep_args import parse_names
from experiments.sweep_run import stopped


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class _Spec:
    world: str
    ugvs: int
    mavs: int
    seed: int
    variant: str


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class _Grid:
    worlds: tuple[str, ...] = ("b", "a")
    ugvs: tuple[int, ...] = (2, 3)
    mavs: int = 0
    runs: int = 2
    furnish: int = 0
    max_iterations: int = 1
    jobs: int = 1


def test_grid_runs_seed_by_seed() -> None:
    """The grid is world x UGVs x seed x variant, the variants of one seed together."""
    cells = [(c["world"], c["ugvs"], c["seed"], v) for c, v in grid(_Grid(), ("y", "x"))]
    assert len(cells) == 2 * 2 * 2 * 2
    assert cells[:3] == [("b", 2, 0, "y"), ("b", 2, 0, "x"), ("b", 2, 1, "y")]


def test_results_are_sorted_by_world_ugvs_variant_seed() -> None:
    """Results come back by world and variant in grid order, then UGVs and seed."""
    specs = [
        _Spec(world=c["world"], ugvs=c["ugvs"], mavs=0, seed=c["seed"], variant=v)
        for c, v in grid(_Grid(), "yx")
    ]
    seen: list[_Spec] = []
    got = run_sweep(specs, lambda s: s, jobs=1, progress=seen.append)
    assert seen == specs
    assert [(s.world, s.ugvs, s.variant, s.seed) for s in got[:3]] == [
        ("b", 2, "y", 0),
        ("b", 2, "y", 1),
        ("b", 2, "x", 0),
    ]
    assert got[-1] == _Spec(world="a", ugvs=3, mavs=0, seed=1, variant="x")


def test_unknown_choice_names_the_choices() -> None:
    """An unknown variant is refused with the names to choose from."""
    with pytest.raises(ExperimentError, match=r"unknown mode\(s\) \['z'\]; choose from \['x'\]"):
        check_choices(("x", "z"), ("x",), "mode")


def test_parse_names_keeps_order_and_drops_repeats() -> None:
    """A comma list gives its names stripped, in order, each once."""
    assert parse_names(" ip, nearest,ip ,", "allocator") == ("ip", "nearest")
    with pytest.raises(ExperimentError, match="give at least one world"):
        parse_names(" , ", "world")


def test_a_worker_ends_when_its_experiment_is_gone() -> None:
    """A pool worker whose parent is not the experiment (it died: SIGTERM skips the pool's
    shutdown) exits by itself instead of running on as an orphan."""
    code = (
        "import time; from experiments.sweep import _exit_with_parent; "
        "_exit_with_parent(-1); time.sleep(60)"
    )
    started = time.monotonic()
    done = subprocess.run([sys.executable, "-c", code], timeout=30, check=False)
    assert done.returncode == 1 and time.monotonic() - started < 20


def test_the_stopped_column_is_the_summarys_word() -> None:
    """The CSV's stopped column is the coordinator's word, as summary.json's."""
    from coordinator.services.run_result import Ending

    def result(completed: bool, word: str | None) -> Any:
        return SimpleNamespace(completed=completed, stopped=word)

    assert stopped(result(False, Ending.unallottable(3).stopped)) == "unallottable"
    assert stopped(result(False, Ending.no_mavs(4).stopped)) == "no_mavs"
    assert stopped(result(False, None)) == "ended"  # an older result file
    assert stopped(result(True, None)) == ""


@dataclasses.dataclass(frozen=True, slots=True)
class _Point:
    agents: int
    total_distance_m: float


def test_equal_curves_are_drawn_side_by_side() -> None:
    """Two modes that drove the same distance (teams off and teams auto that formed one team)
    are both visible: their points sit DODGE_AGENTS apart, the ticks stay on the counts."""
    from experiments.plots.sweep import DODGE_AGENTS, mean_curve, panels

    rows = [_Point(2, 129.5), _Point(2, 129.5), _Point(4, 200.0)]
    fig, (ax,) = panels(1, width_in=4.0, height_in=3.0)
    mean_curve(ax, rows, "total_distance_m", "centralized", "tab:red", slot=(0, 2))
    mean_curve(ax, rows, "total_distance_m", "teams", "tab:blue", slot=(1, 2))
    first, second = (bars.lines[0].get_xdata() for bars in ax.containers)
    assert list(first) == pytest.approx([2 - DODGE_AGENTS / 2, 4 - DODGE_AGENTS / 2])
    assert list(second) == pytest.approx([2 + DODGE_AGENTS / 2, 4 + DODGE_AGENTS / 2])
    assert list(ax.get_xticks()) == [2, 4]
    assert ax.get_xlim() == pytest.approx((1.5, 4.5))
    fig.clf()
