"""Tests of ``tandem-sim experiment watchman`` (thesis Fig. 2.3 and Table 2.1)."""

from __future__ import annotations

import argparse
import csv
import itertools
import math
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from cli.experiment_watchman import register, run
from coordinator.watchman import DepotMode, brute_force_gtsp, reduce_to_gtsp
from experiments.errors import ExperimentError
from experiments.watchman import (
    ExperimentConfig,
    MethodRow,
    SweepRow,
    grid_shape,
    problem_for_seed,
    table_methods,
)
from experiments.watchman_reference import THESIS_COUNTERPART, counterpart_time_s

TOL = 1e-6
TINY = [
    "--seeds", "2", "--robots", "1,2", "--targets", "2,3", "--viewpoints", "9",
    "--fixed-targets", "3", "--fixed-robots", "2", "--time-limit", "10",
    "--heuristic-time", "0.2",
]  # fmt: skip


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    return parser.parse_args(["watchman", *argv])


def _read(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One tiny run of the whole command, shared by the tests below."""
    folder = tmp_path_factory.mktemp("watchman-experiment")
    assert run(_parse([*TINY, "--out", str(folder)])) == 0
    return folder


def _sweep_rows(out: Path) -> list[dict[str, str]]:
    return _read(out / "fig2_3.csv")


def test_csv_columns(out: Path) -> None:
    """The per-instance CSVs have exactly the row dataclasses' fields as columns."""
    assert list(_sweep_rows(out)[0]) == list(SweepRow.__dataclass_fields__)
    assert list(_read(out / "table2_1.csv")[0]) == list(MethodRow.__dataclass_fields__)


def test_summary_csv_has_mean_min_max(out: Path) -> None:
    """The Fig. 2.3 summary holds mean/min/max of cost and time for every setting."""
    rows = _read(out / "fig2_3_summary.csv")
    for name in ("exact_cost", "exact_time_s"):
        for stat in ("mean", "min", "max"):
            assert f"{name}_{stat}" in rows[0]
    settings = {(r["sweep"], r["robots"], r["targets"]) for r in rows}
    assert settings == {("robots", "1", "3"), ("robots", "2", "3")} | {
        ("targets", "2", "2"),
        ("targets", "2", "3"),
    }
    for r in rows:
        assert float(r["exact_cost_min"]) <= float(r["exact_cost_mean"])
        assert float(r["exact_cost_mean"]) <= float(r["exact_cost_max"])


def test_png_files_are_png(out: Path) -> None:
    """Both plots exist and start with the PNG signature."""
    for name in ("fig2_3.png", "table2_1.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_table_summary_gives_thesis_times_nan_where_none(out: Path) -> None:
    """The Table 2.1 summary carries the thesis's time per method; NaN, never 0, if none."""
    rows = {r["method"]: r for r in _read(out / "table2_1_summary.csv")}
    assert float(rows["exact-milp"]["thesis_time_s"]) == 40.0
    assert float(rows["noon-bean+milp"]["thesis_time_s"]) == 2.7
    assert math.isnan(float(rows["ortools"]["thesis_time_s"]))


def test_every_method_has_a_reference_entry() -> None:
    """Each Table 2.1 method names its thesis counterpart (or none, with a NaN time)."""
    for method in table_methods(ExperimentConfig()):
        assert method.name in THESIS_COUNTERPART
        time_s = counterpart_time_s(method.name)
        assert math.isnan(time_s) or time_s > 0
    assert math.isnan(counterpart_time_s("no-such-method"))


def test_exact_is_proven_and_not_longer_than_heuristic(out: Path) -> None:
    """On every row the exact MILP is proven optimal and no longer than OR-Tools."""
    for r in _sweep_rows(out):
        assert r["exact_proven"] == "True"
        assert float(r["exact_cost"]) <= float(r["heuristic_cost"]) * (1 + TOL)


def test_table_exact_not_longer_than_any_method(out: Path) -> None:
    """In Table 2.1 the proven exact length is at most every other method's length."""
    rows = _read(out / "table2_1.csv")
    for seed in {r["seed"] for r in rows}:
        mine = {r["method"]: r for r in rows if r["seed"] == seed}
        assert set(mine) == {m.name for m in table_methods(ExperimentConfig())}
        assert mine["exact-milp"]["proven_optimal"] == "True"
        best = float(mine["exact-milp"]["cost"])
        for r in mine.values():
            assert best <= float(r["cost"]) * (1 + TOL)


def test_noon_bean_milp_matches_exact_when_proven(out: Path) -> None:
    """A proven Noon–Bean ATSP optimum decodes to the exact length (within rounding)."""
    rows = _read(out / "table2_1.csv")
    for seed in {r["seed"] for r in rows}:
        mine = {r["method"]: r for r in rows if r["seed"] == seed}
        nb = mine["noon-bean+milp"]
        if nb["proven_optimal"] == "True":
            gap = float(nb["cost"]) - float(mine["exact-milp"]["cost"])
            assert gap <= float(nb["rounding_error_bound"]) + TOL


def test_cost_never_decreases_with_targets(out: Path) -> None:
    """Same seed, more targets (a superset): the optimal length does not decrease."""
    rows = [r for r in _sweep_rows(out) if r["sweep"] == "targets"]
    for seed in {r["seed"] for r in rows}:
        costs = sorted(
            (int(r["targets"]), float(r["exact_cost"])) for r in rows if r["seed"] == seed
        )
        for (_, a), (_, b) in itertools.pairwise(costs):
            assert a <= b * (1 + TOL)


def test_added_robot_never_lengthens_the_optimum(out: Path) -> None:
    """Same seed, one more robot (interchangeable depots): the optimum does not grow, since
    the new robot may stay at its depot at no cost."""
    rows = [r for r in _sweep_rows(out) if r["sweep"] == "robots"]
    by = {(r["seed"], int(r["robots"])): r for r in rows}
    for (seed, m), r in by.items():
        assert float(r["empty_route_cost"]) == 0.0
        prev = by.get((seed, m - 1))
        if prev is not None:
            assert float(r["exact_cost"]) <= float(prev["exact_cost"]) * (1 + TOL)


@pytest.mark.parametrize("seed", [0, 1])
def test_methods_against_brute_force(seed: int) -> None:
    """Exact methods reach the brute-force optimum; no method goes below it."""
    cfg = ExperimentConfig(
        seeds=1,
        robots=(2,),
        targets=(2,),
        viewpoints=9,
        fixed_targets=2,
        fixed_robots=2,
        range_m=1.5,
        heuristic_s=0.2,
        time_limit_s=10.0,
    )
    problem = problem_for_seed(cfg, seed)
    inst = reduce_to_gtsp(problem, 2, DepotMode.INTERCHANGEABLE).instance
    best = brute_force_gtsp(inst).cost
    for method in table_methods(cfg):
        r = method.solve(inst)
        assert r.cost >= best - TOL
        assert r.lower_bound <= best + TOL
        if r.proven_optimal:
            assert r.cost <= best + r.rounding_error_bound + TOL


def test_same_seed_same_problem() -> None:
    """A seed always draws the same instance."""
    cfg = ExperimentConfig(viewpoints=9, fixed_targets=3, targets=(3,), robots=(2,))
    a, b = problem_for_seed(cfg, 3), problem_for_seed(cfg, 3)
    assert a.targets == b.targets and a.depots == b.depots


@given(st.integers(3, 12), st.integers(3, 12))
def test_grid_shape_factorises(nx: int, ny: int) -> None:
    """A product of two factors >= 3 maps to a near-square grid of the same size."""
    gx, gy = grid_shape(nx * ny)
    assert gx * gy == nx * ny and gx >= gy >= 3
    assert gx - gy <= max(nx, ny) - min(nx, ny)


@pytest.mark.parametrize("count", [7, 8, 11, 13])
def test_grid_shape_rejects_counts_without_grid(count: int) -> None:
    """A viewpoint count with no nx * ny factorisation (nx, ny >= 3) is refused."""
    with pytest.raises(ExperimentError, match="viewpoints must be a product"):
        grid_shape(count)


def test_cli_bad_viewpoints_exit_code_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--viewpoints 7`` exits with 2 and says what to give."""
    assert run(_parse(["--viewpoints", "7", "--out", str(tmp_path)])) == 2
    assert "viewpoints must be a product" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("field", "value"),
    [("seeds", 0), ("time_limit_s", float("nan")), ("heuristic_s", 0.0), ("robots", ())],
)
def test_config_rejects_bad_values(field: str, value: object) -> None:
    """Invalid configuration values raise ExperimentError naming the problem."""
    with pytest.raises(ExperimentError):
        ExperimentConfig(**{field: value})  # type: ignore[arg-type]  # deliberately bad input


def test_own_depots_refused_for_multi_robot_table() -> None:
    """The Noon–Bean table cannot bind several robots to their own depots."""
    with pytest.raises(ExperimentError, match="Noon–Bean"):
        ExperimentConfig(depots=DepotMode.OWN, table_robots=2)
