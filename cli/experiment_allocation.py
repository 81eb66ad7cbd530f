"""``tandem-sim experiment allocation``: Dewan et al. 2013 Fig. 4, as CSV + PNG.

Every (world, UGV count, allocator, seed) exploration of :mod:`experiments.allocation`, in
``--jobs`` worker processes with a progress bar. Writes under ``--out``:
``allocation_runs.csv`` (one row per run), ``allocation_iterations.csv`` (one row per
iteration: frontiers and times), ``allocation_summary.csv`` (mean/std per world, UGVs and
allocator), ``allocation_compare.csv`` (per world and UGVs: mean distance per allocator and
the ip/incremental ratio), ``distance.png`` (Fig. 4(a)-(c)), ``time.png`` ((d)-(f)),
``time_vs_frontiers.png`` ((g)) and, when ``ip-relaxed`` ran beside ``ip``, ``relaxed.png``
((h)-(i)); prints the comparison table.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from cli.common import USER_ERRORS, HelpFormatter, check_out_dir, fail
from coordinator.errors import CoordinatorError
from experiments.allocation import run_experiment
from experiments.allocation_config import AllocationConfig, allocator_names, parse_counts
from experiments.allocation_rows import RunOutcome
from experiments.allocation_summary import compare, report, summarise
from experiments.errors import ExperimentError
from experiments.plots.allocation import (
    plot_distance,
    plot_relaxed,
    plot_time,
    plot_time_vs_frontiers,
)
from experiments.tables import as_dicts, write_rows
from sims.errors import SimError
from sims.worlds import elevated_world_names

__all__ = ["PROG", "config_from_args", "register", "run"]

PROG = "tandem-sim experiment allocation"
ERRORS: tuple[type[Exception], ...] = (*USER_ERRORS, SimError, CoordinatorError, ExperimentError)


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``allocation`` to the ``experiment`` sub-commands."""
    p = subparsers.add_parser(
        "allocation",
        help="Dewan et al. 2013 Fig. 4: distance and time of ip vs incremental vs nearest",
        description=(
            "UGV+MAV explorations per world, UGV count, allocator and seeded start poses "
            "(seed = run index), as CSV and PNG in the manner of Dewan et al. 2013 Fig. 4."
        ),
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "--worlds",
        default=",".join(elevated_world_names()),
        help="comma-separated built-in worlds or map/world files",
    )
    p.add_argument(
        "--ugv",
        default="2..6",
        help="UGV counts: N, A..B (inclusive) or a comma list of them (with --mav 2: 4-8 agents)",
    )
    p.add_argument("--mav", type=int, default=2, help="MAVs in every run")
    p.add_argument("--runs", type=int, default=10, help="seeded start poses per setting")
    p.add_argument(
        "--allocators",
        default="ip,incremental,nearest",
        help=f"comma-separated, from {allocator_names()} (the relaxed ones drop Eq. 7 and C)",
    )
    p.add_argument("--furnish", type=int, default=0, help="desks added to every world (seeded)")
    p.add_argument("--max-iterations", type=int, default=1000, help="iteration cap per run")
    p.add_argument(
        "--jobs", type=int, default=os.cpu_count() or 1, help="worker processes (1: in process)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--out", type=Path, default=Path("out/experiment-allocation"), help="folder for results"
    )
    p.set_defaults(func=run)


def _names(text: str, what: str) -> tuple[str, ...]:
    names = tuple(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    if not names:
        raise ExperimentError(f"give at least one {what} (comma-separated), got {text!r}")
    return names


def config_from_args(args: argparse.Namespace) -> AllocationConfig:
    """The sweep the flags describe.

    Raises:
        ExperimentError: a bad range, count, world or allocator.
    """
    return AllocationConfig(
        worlds=_names(args.worlds, "world"),
        ugvs=parse_counts(args.ugv, "--ugv"),
        mavs=args.mav,
        runs=args.runs,
        allocators=_names(args.allocators, "allocator"),
        furnish=args.furnish,
        max_iterations=args.max_iterations,
        jobs=args.jobs,
    )


def _sweep(cfg: AllocationConfig, show: bool) -> list[RunOutcome]:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    total = len(cfg.specs())
    with Progress(
        TextColumn("runs"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        TextColumn("{task.fields[last]}"),
        disable=not show,
    ) as bar:
        task = bar.add_task("allocation", total=total, last="")

        def progress(outcome: RunOutcome) -> None:
            r = outcome.row
            state = "completed" if r.completed else (r.stopped or "not completed")
            last = (
                f"{r.world} {r.ugvs}+{r.mavs} {r.allocator} seed {r.seed}: "
                f"{r.total_distance_m:.0f} m, {state}"
            )
            bar.update(task, advance=1, last=last)

        return run_experiment(cfg, progress=progress)


def run(args: argparse.Namespace) -> int:
    """Run the sweep; write CSV and PNG files under ``--out``; print the table."""
    out: Path = args.out
    try:
        cfg = config_from_args(args)
        check_out_dir(out)
        outcomes = _sweep(cfg, not args.no_progress)
        rows = [o.row for o in outcomes]
        iterations = [it for o in outcomes for it in o.iterations]
        write_rows(out / "allocation_runs.csv", as_dicts(rows))
        if iterations:
            write_rows(out / "allocation_iterations.csv", as_dicts(iterations))
            plot_time_vs_frontiers(iterations, out / "time_vs_frontiers.png")
        write_rows(out / "allocation_summary.csv", summarise(rows))
        write_rows(out / "allocation_compare.csv", _uniform(compare(rows)))
        plot_distance(rows, out / "distance.png")
        plot_time(rows, out / "time.png")
        relaxed = plot_relaxed(rows, out / "relaxed.png")
    except ERRORS as exc:
        return fail(PROG, exc)
    except OSError as exc:
        return fail(PROG, f"cannot write under {out}: {exc.strerror}")
    print(report(rows))
    if relaxed is None:
        print("relaxed.png not drawn: add ip-relaxed (and incremental-relaxed) to --allocators")
    print(f"wrote CSV and PNG files under {out}")
    return 0


def _uniform(rows: list[dict[str, object]]) -> list[dict[str, object]]:
    """The same columns in every row (a setting may lack an allocator), for the CSV."""
    keys = list(dict.fromkeys(k for r in rows for k in r))
    return [{k: r.get(k) for k in keys} for r in rows]
