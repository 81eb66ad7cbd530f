"""``tandem-sim experiment teams``: Dewan et al. 2013 Fig. 5, as CSV + PNG.

Every (world, UGV count, mode, seed) exploration of :mod:`experiments.teams` — modes
``centralized`` (``--teams off --comm ideal``), ``teams`` (``--teams auto``, ideal) and
``teams-loss`` (``--teams auto --comm range:R,loss:P``) — in ``--jobs`` worker processes
with a progress bar. Writes under ``--out``: ``teams_runs.csv`` (one row per run),
``teams_iterations.csv`` (one row per iteration: teams, frontiers, times),
``teams_summary.csv`` (mean/std per world, UGVs and mode), ``teams_compare.csv`` (per world
and UGVs: distance and allocation time per mode and their ratios to centralized),
``distance.png`` (Fig. 5(a)), ``time.png`` (Fig. 5(b)) and ``time_per_iteration.png``;
prints the comparison table.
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
from cli.flags import add_quick
from experiments.plots.teams import plot_distance, plot_time, plot_time_per_iteration
from experiments.sweep_args import parse_names
from experiments.teams import run_experiment
from experiments.teams_config import MODES, TeamsConfig
from experiments.teams_rows import IterationRow, RunRow
from experiments.teams_summary import compare, report, summarise

__all__ = ["PROG", "config_from_args", "register", "run"]

PROG = "tandem-sim experiment teams"
#: Three floor maps of different shape: a corridor, a loop of rooms, a room with a corner.
DEFAULT_WORLDS = "corridor,loop_with_corridor,room_with_corner"
#: ``--quick``: three complete runs (one per mode) of two UGVs in the corridor.
QUICK: dict[str, object] = {"worlds": "corridor", "ugv": "2", "runs": 1}


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``teams`` to the ``experiment`` sub-commands."""
    p = subparsers.add_parser(
        "teams",
        help="Dewan et al. 2013 Fig. 5: distance and time of centralized vs team mode "
        "vs team mode with comm loss",
        description=(
            "Explorations per world, UGV count, mode and seeded start poses (seed = run "
            "index): centralized (--teams off --comm ideal), teams (--teams TEAM_COUNT, "
            "ideal) and teams-loss (--teams TEAM_COUNT --comm LOSSY_COMM), as CSV and PNG "
            "in the manner of Dewan et al. 2013 Fig. 5."
        ),
        formatter_class=HelpFormatter,
    )
    add_grid_arguments(p, worlds=DEFAULT_WORLDS, ugv="2,4,6", mav=0, runs=5)
    p.add_argument("--modes", default=",".join(MODES), help=f"comma-separated, from {list(MODES)}")
    p.add_argument(
        "--team-count",
        default="auto",
        help="the team modes' --teams: auto (Eq. 11 trigger, guessed number) or a number",
    )
    p.add_argument(
        "--lossy-comm",
        default="range:10,loss:0.1",
        help="the teams-loss mode's --comm: range:R[,los][,loss:P]",
    )
    p.add_argument(
        "--team-split-m",
        type=float,
        default=None,
        help="auto's split distance [m] in both team modes; None: the comm range, or "
        "20 m on an ideal network (as tandem-sim explore)",
    )
    p.add_argument("--allocator", default="ip", help="the allocator of every run")
    add_run_arguments(p)
    p.add_argument(
        "--report-timeout-s",
        type=float,
        default=2.0,
        help="how long a coordinator waits for a lost report [s] (drives take no wall time)",
    )
    add_pool_arguments(p, out=Path("out/experiment-teams"))
    add_quick(p, QUICK)
    p.set_defaults(func=run)


def config_from_args(args: argparse.Namespace) -> TeamsConfig:
    """The sweep the flags describe.

    Raises:
        ExperimentError: a bad range, count, world, mode, team count or comm string.
    """
    return TeamsConfig(
        **sweep_settings(args),
        modes=parse_names(args.modes, "mode"),
        team_count=args.team_count,
        lossy_comm=args.lossy_comm,
        team_split_m=args.team_split_m,
        allocator=args.allocator,
        report_timeout_s=args.report_timeout_s,
    )


def _draw(rows: list[RunRow], iterations: list[IterationRow], out: Path) -> list[str]:
    """Fig. 5's figures and the allocation time of every iteration."""
    if iterations:
        plot_time_per_iteration(iterations, out / "time_per_iteration.png")
    plot_distance(rows, out / "distance.png")
    plot_time(rows, out / "time.png")
    return []


COMMAND: SweepCommand[TeamsConfig, RunRow, IterationRow] = SweepCommand(
    prog=PROG,
    name="teams",
    config=config_from_args,
    sweep=run_experiment,
    variant=lambda row: row.mode,
    summarise=summarise,
    compare=compare,
    draw=_draw,
    report=report,
)


def run(args: argparse.Namespace) -> int:
    """Run the sweep; write CSV and PNG files under ``--out``; print the table."""
    return run_sweep_command(COMMAND, args)
