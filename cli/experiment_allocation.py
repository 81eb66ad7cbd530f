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
from pathlib import Path

from cli.common import HelpFormatter
from cli.experiment_sweep import (
    SweepCommand,
    add_grid_arguments,
    add_pool_arguments,
    add_run_arguments,
    run_sweep_command,
    sweep_settings,
)
from experiments.allocation import run_experiment
from experiments.allocation_config import AllocationConfig, allocator_names
from experiments.allocation_rows import IterationRow, RunRow
from experiments.allocation_summary import compare, report, summarise
from experiments.plots.allocation import (
    plot_distance,
    plot_relaxed,
    plot_time,
    plot_time_vs_frontiers,
)
from experiments.sweep_args import parse_names
from sims.worlds import elevated_world_names

__all__ = ["PROG", "config_from_args", "register", "run"]

PROG = "tandem-sim experiment allocation"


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
    add_grid_arguments(
        p,
        worlds=",".join(elevated_world_names()),
        ugv="2..6",
        ugv_note=" (with --mav 2: 4-8 agents)",
        mav=2,
        runs=10,
    )
    p.add_argument(
        "--allocators",
        default="ip,incremental,nearest",
        help=f"comma-separated, from {allocator_names()} (the relaxed ones drop Eq. 7 and C)",
    )
    add_run_arguments(p)
    add_pool_arguments(p, out=Path("out/experiment-allocation"))
    p.set_defaults(func=run)


def config_from_args(args: argparse.Namespace) -> AllocationConfig:
    """The sweep the flags describe.

    Raises:
        ExperimentError: a bad range, count, world or allocator.
    """
    return AllocationConfig(
        **sweep_settings(args), allocators=parse_names(args.allocators, "allocator")
    )


def _draw(rows: list[RunRow], iterations: list[IterationRow], out: Path) -> list[str]:
    """Fig. 4's figures; a note when (h)-(i) lack their relaxed runs."""
    if iterations:
        plot_time_vs_frontiers(iterations, out / "time_vs_frontiers.png")
    plot_distance(rows, out / "distance.png")
    plot_time(rows, out / "time.png")
    if plot_relaxed(rows, out / "relaxed.png") is None:
        return ["relaxed.png not drawn: add ip-relaxed (and incremental-relaxed) to --allocators"]
    return []


def _uniform(rows: list[dict[str, object]]) -> list[dict[str, object]]:
    """The same columns in every row (a setting may lack an allocator), for the CSV."""
    keys = list(dict.fromkeys(k for r in rows for k in r))
    return [{k: r.get(k) for k in keys} for r in rows]


COMMAND: SweepCommand[AllocationConfig, RunRow, IterationRow] = SweepCommand(
    prog=PROG,
    name="allocation",
    config=config_from_args,
    sweep=run_experiment,
    variant=lambda row: row.allocator,
    summarise=summarise,
    compare=lambda rows: _uniform(compare(rows)),
    draw=_draw,
    report=report,
)


def run(args: argparse.Namespace) -> int:
    """Run the sweep; write CSV and PNG files under ``--out``; print the table."""
    return run_sweep_command(COMMAND, args)
