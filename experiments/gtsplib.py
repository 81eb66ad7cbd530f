"""``tandem-sim experiment gtsplib``: every GTSPLIB file of a folder with both solvers.

For each ``.gtsp`` file (sorted by name) the registry's ``heuristic`` and ``exact`` solvers
run with the same time limit; one row per (instance, solver) gives the best known value
(from a ``values.csv`` beside the files, columns ``instance`` and ``value``, when there is
one), the tour length, its gap to the best known value, the time to the best tour, the
solve time, and whether the tour was proven optimal or else the lower bound reached.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from coordinator.errors import CoordinatorError
from coordinator.watchman import check_solution, make_solver, read_gtsplib
from experiments.errors import ExperimentError

__all__ = ["SOLVER_NAMES", "GtspLibRow", "best_known", "report", "run_gtsplib"]

#: The registry solvers every instance runs with.
SOLVER_NAMES = ("heuristic", "exact")


@dataclass(frozen=True, slots=True, kw_only=True)
class GtspLibRow:
    """One solve of one GTSPLIB instance.

    Attributes:
        instance: file name without ``.gtsp``.
        clusters: number of clusters.
        nodes: number of vertices.
        solver: registry name of the solver run.
        produced_by: the solver that produced the tour (``GtspSolution.producer``: an
            exact solver's warm start, or the solver itself).
        best_known: best known value (NaN when the folder's values.csv has none).
        tour: length of the tour found.
        gap_pct: ``100 (tour / best_known - 1)`` (NaN without a best known value).
        time_to_best_s: when the tour was found (the solve time if not reported).
        solve_time_s: wall time of the solve.
        proven: the tour was proven optimal.
        lower_bound: the proven lower bound (0: none).
    """

    instance: str
    clusters: int
    nodes: int
    solver: str
    produced_by: str
    best_known: float
    tour: float
    gap_pct: float
    time_to_best_s: float
    solve_time_s: float
    proven: bool
    lower_bound: float


def best_known(folder: Path) -> dict[str, float]:
    """Best known values from ``folder/values.csv`` (empty when the file is absent).

    Raises:
        ExperimentError: the file lacks an ``instance`` or ``value`` column, or a value is
            not a number.
    """
    path = folder / "values.csv"
    if not path.exists():
        return {}
    with path.open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    out: dict[str, float] = {}
    for i, row in enumerate(rows):
        if "instance" not in row or "value" not in row:
            raise ExperimentError(f"{path} needs columns 'instance' and 'value'")
        try:
            out[row["instance"]] = float(row["value"])
        except ValueError:
            raise ExperimentError(
                f"{path} row {i + 2}: value {row['value']!r} is not a number"
            ) from None
    return out


def run_gtsplib(
    folder: Path,
    time_limit_s: float,
    solvers: Sequence[str] = SOLVER_NAMES,
    progress: Callable[[str], None] | None = None,
) -> list[GtspLibRow]:
    """Solve every ``.gtsp`` file of ``folder`` with each of ``solvers``.

    Raises:
        ExperimentError: the folder does not exist or holds no ``.gtsp`` file, or the time
            limit is not a positive number.
    """
    if not (math.isfinite(time_limit_s) and time_limit_s > 0):
        raise ExperimentError(f"time limit must be a number > 0, got {time_limit_s}")
    if not folder.is_dir():
        raise ExperimentError(f"{folder} is not a folder; give the folder of .gtsp files")
    files = sorted(folder.glob("*.gtsp"))
    if not files:
        raise ExperimentError(f"no .gtsp file in {folder}")
    known = best_known(folder)
    rows: list[GtspLibRow] = []
    for path in files:
        try:
            inst = read_gtsplib(path).instance
        except CoordinatorError as exc:
            raise ExperimentError(str(exc)) from exc
        best = known.get(path.stem, math.nan)
        for name in solvers:
            try:
                sol = make_solver(name, time_limit_s, inst.n).solve(inst)
            except CoordinatorError as exc:
                raise ExperimentError(f"{path.name} with {name}: {exc}") from exc
            check_solution(inst, sol.routes, sol.finishes)
            found = sol.solve_time_s if sol.time_to_best_s is None else sol.time_to_best_s
            row = GtspLibRow(
                instance=path.stem,
                clusters=len(inst.clusters),
                nodes=inst.n,
                solver=name,
                produced_by=sol.producer,
                best_known=best,
                tour=sol.cost,
                gap_pct=100 * (sol.cost / best - 1) if best > 0 else math.nan,
                time_to_best_s=found,
                solve_time_s=sol.solve_time_s,
                proven=sol.proven_optimal,
                lower_bound=sol.lower_bound if sol.has_bound else 0.0,
            )
            rows.append(row)
            if progress is not None:
                progress(_line(row))
    return rows


def _line(r: GtspLibRow) -> str:
    proof = "proven" if r.proven else (f"bound {r.lower_bound:.0f}" if r.lower_bound else "-")
    return (
        f"{r.instance:12s} {r.best_known:9.0f} {r.solver:9s} {r.tour:9.0f} {r.gap_pct:7.3f}% "
        f"{r.time_to_best_s:7.2f} {r.solve_time_s:7.2f} {proof}"
    )


def report(rows: Sequence[GtspLibRow]) -> str:
    """The rows as a fixed-width table, then mean and worst gap per solver."""
    head = (
        f"{'instance':12s} {'best':>9s} {'solver':9s} {'tour':>9s} {'gap':>8s} "
        f"{'to best':>7s} {'time':>7s} proven or bound"
    )
    lines = [head, *(_line(r) for r in rows)]
    for name in dict.fromkeys(r.solver for r in rows):
        gaps = [r.gap_pct for r in rows if r.solver == name and not math.isnan(r.gap_pct)]
        if gaps:
            lines.append(
                f"{name}: mean gap {sum(gaps) / len(gaps):.3f}%, worst {max(gaps):.3f}% "
                f"over {len(gaps)} instance(s)"
            )
    return "\n".join(lines)
