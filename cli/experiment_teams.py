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
import os
from pathlib import Path

from cli.common import USER_ERRORS, HelpFormatter, check_out_dir, fail
from cli.flags import add_quick
from coordinator.errors import CoordinatorError
from experiments.errors import ExperimentError
from experiments.plots.teams import plot_distance, plot_time, plot_time_per_iteration
from experiments.tables import as_dicts, write_rows
from experiments.teams import run_experiment
from experiments.teams_config import MODES, TeamsConfig, parse_counts
from experiments.teams_rows import RunOutcome
from experiments.teams_summary import compare, report, summarise
from sims.errors import SimError

__all__ = ["PROG", "config_from_args", "register", "run"]

PROG = "tandem-sim experiment teams"
ERRORS: tuple[type[Exception], ...] = (*USER_ERRORS, SimError, CoordinatorError, ExperimentError)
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
    p.add_argument(
        "--worlds", default=DEFAULT_WORLDS, help="comma-separated built-in worlds or map files"
    )
    p.add_argument(
        "--ugv", default="2,4,6", help="UGV counts: N, A..B (inclusive) or a comma list of them"
    )
    p.add_argument("--mav", type=int, default=0, help="MAVs in every run")
    p.add_argument("--runs", type=int, default=5, help="seeded start poses per setting")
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
    p.add_argument("--furnish", type=int, default=0, help="desks added to every world (seeded)")
    p.add_argument("--max-iterations", type=int, default=1000, help="iteration cap per run")
    p.add_argument(
        "--report-timeout-s",
        type=float,
        default=2.0,
        help="how long a coordinator waits for a lost report [s] (drives take no wall time)",
    )
    p.add_argument(
        "--jobs", type=int, default=os.cpu_count() or 1, help="worker processes (1: in process)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--out", type=Path, default=Path("out/experiment-teams"), help="folder for results"
    )
    add_quick(p, QUICK)
    p.set_defaults(func=run)


def _names(text: str, what: str) -> tuple[str, ...]:
    names = tuple(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    if not names:
        raise ExperimentError(f"give at least one {what} (comma-separated), got {text!r}")
    return names


def config_from_args(args: argparse.Namespace) -> TeamsConfig:
    """The sweep the flags describe.

    Raises:
        ExperimentError: a bad range, count, world, mode, team count or comm string.
    """
    return TeamsConfig(
        worlds=_names(args.worlds, "world"),
        ugvs=parse_counts(args.ugv, "--ugv"),
        mavs=args.mav,
        runs=args.runs,
        modes=_names(args.modes, "mode"),
        team_count=args.team_count,
        lossy_comm=args.lossy_comm,
        team_split_m=args.team_split_m,
        allocator=args.allocator,
        furnish=args.furnish,
        max_iterations=args.max_iterations,
        report_timeout_s=args.report_timeout_s,
        jobs=args.jobs,
    )


def _sweep(cfg: TeamsConfig, show: bool) -> list[RunOutcome]:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    with Progress(
        TextColumn("runs"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        TextColumn("{task.fields[last]}"),
        disable=not show,
    ) as bar:
        task = bar.add_task("teams", total=len(cfg.specs()), last="")

        def progress(outcome: RunOutcome) -> None:
            r = outcome.row
            state = "completed" if r.completed else (r.stopped or "not completed")
            last = (
                f"{r.world} {r.ugvs}+{r.mavs} {r.mode} seed {r.seed}: "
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
        write_rows(out / "teams_runs.csv", as_dicts(rows))
        if iterations:
            write_rows(out / "teams_iterations.csv", as_dicts(iterations))
            plot_time_per_iteration(iterations, out / "time_per_iteration.png")
        write_rows(out / "teams_summary.csv", summarise(rows))
        write_rows(out / "teams_compare.csv", compare(rows))
        plot_distance(rows, out / "distance.png")
        plot_time(rows, out / "time.png")
    except ERRORS as exc:
        return fail(PROG, exc)
    except OSError as exc:
        return fail(PROG, f"cannot write under {out}: {exc.strerror}")
    print(report(rows))
    print(f"wrote CSV and PNG files under {out}")
    return 0
