"""``experiment gtsplib`` rows name the solver that produced each tour."""

from __future__ import annotations

import shutil
from pathlib import Path

from experiments.gtsplib import run_gtsplib

DATA = Path(__file__).resolve().parents[1] / "data" / "gtsp"


def test_exact_row_credits_its_warm_start(tmp_path: Path) -> None:
    """The exact row's ``produced_by`` is the warm start that found the proven tour."""
    shutil.copy(DATA / "3burma14.gtsp", tmp_path)
    rows = run_gtsplib(tmp_path, 2.0, solvers=("exact",))
    (row,) = rows
    assert row.proven
    assert row.produced_by.startswith("pyvrp")
    assert 0 <= row.time_to_best_s <= row.solve_time_s
