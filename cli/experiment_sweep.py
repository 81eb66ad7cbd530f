"""What the exploration-sweep commands share: their flags, the progress bar, run and write.

``tandem-sim experiment allocation`` and ``tandem-sim experiment teams`` both run a grid of
explorations (:mod:`experiments.sweep`) with a progress bar, write ``<name>_runs.csv``,
``<name>_iterations.csv``, ``<name>_summary.csv`` and ``<name>_compare.csv`` under
``--out``, draw their figures and print their table; the flags they share mean the same.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Generic, Protocol, TypedDict, TypeVar

from cli.common import USER_ERRORS, check_out_dir, fail
from coordinator.errors import CoordinatorError
from experiments.errors import ExperimentError
from experiments.sweep_args import parse_counts, parse_names
from experiments.sweep_rows import RowLike
from experiments.tables import as_dicts, write_rows
from sims.errors import SimError

__all__ = [
    "ERRORS",
    "SweepCommand",
    "SweepSettings",
    "add_grid_arguments",
    "add_pool_arguments",
    "add_run_arguments",
    "run_sweep_command",
    "sweep_settings",
]

#: What a sweep command reports as a user error (exit 2).
ERRORS: tuple[type[Exception], ...] = (*USER_ERRORS, SimError, CoordinatorError, ExperimentError)


def add_grid_arguments(
    p: argparse.ArgumentParser, *, worlds: str, ugv: str, ugv_note: str = "", mav: int, runs: int
) -> None:
    """``--worlds``, ``--ugv``, ``--mav`` and ``--runs``: the grid's axes, with defaults."""
    p.add_argument(
        "--worlds", default=worlds, help="comma-separated built-in worlds or map/world files"
    )
    p.add_argument(
        "--ugv",
        default=ugv,
        help="UGV counts: N, A..B (inclusive) or a comma list of them" + ugv_note,
    )
    p.add_argument("--mav", type=int, default=mav, help="MAVs in every run")
    p.add_argument("--runs", type=int, default=runs, help="seeded start poses per setting")


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    """``--furnish`` and ``--max-iterations``: what every run of the grid shares."""
    p.add_argument("--furnish", type=int, default=0, help="desks added to every world (seeded)")
    p.add_argument("--max-iterations", type=int, default=1000, help="iteration cap per run")


def add_pool_arguments(p: argparse.ArgumentParser, *, out: Path) -> None:
    """``--jobs``, ``--no-progress`` and ``--out``: where the runs go and their results."""
    p.add_argument(
        "--jobs", type=int, default=os.cpu_count() or 1, help="worker processes (1: in process)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--out", type=Path, default=out, help="folder for results")


class SweepSettings(TypedDict):
    """The config fields the shared flags set (:class:`experiments.sweep.SweepConfig`)."""

    worlds: tuple[str, ...]
    ugvs: tuple[int, ...]
    mavs: int
    runs: int
    furnish: int
    max_iterations: int
    jobs: int


def sweep_settings(args: argparse.Namespace) -> SweepSettings:
    """What the shared flags say.

    Raises:
        ExperimentError: no world, or a bad UGV range or count.
    """
    return SweepSettings(
        worlds=parse_names(args.worlds, "world"),
        ugvs=parse_counts(args.ugv, "--ugv"),
        mavs=args.mav,
        runs=args.runs,
        furnish=args.furnish,
        max_iterations=args.max_iterations,
        jobs=args.jobs,
    )


R = TypeVar("R", bound=RowLike)
It = TypeVar("It")
R_co = TypeVar("R_co", bound=RowLike, covariant=True)
It_co = TypeVar("It_co", covariant=True)


class _Outcome(Protocol[R_co, It_co]):
    """What a worker sends back for one run: its row and its iterations' rows."""

    @property
    def row(self) -> R_co: ...
    @property
    def iterations(self) -> tuple[It_co, ...]: ...


class _Config(Protocol):
    def specs(self) -> Sequence[object]: ...


C = TypeVar("C", bound=_Config)


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepCommand(Generic[C, R, It]):
    """One sweep command's own parts; :func:`run_sweep_command` runs them in order.

    Attributes:
        prog: the command's name in error lines.
        name: the CSV files' prefix and the progress bar's task.
        config: the sweep the parsed flags describe.
        sweep: every run of a config, calling its argument with each outcome as it arrives.
        variant: the name of what a row's run compares (its allocator, its mode).
        summarise: rows of ``<name>_summary.csv``.
        compare: rows of ``<name>_compare.csv``.
        draw: writes the figures under a folder; returns notes to print below the table.
        report: the table printed at the end.
    """

    prog: str
    name: str
    config: Callable[[argparse.Namespace], C]
    sweep: Callable[[C, Callable[[_Outcome[R, It]], None]], Sequence[_Outcome[R, It]]]
    variant: Callable[[R], str]
    summarise: Callable[[list[R]], list[dict[str, object]]]
    compare: Callable[[list[R]], list[dict[str, object]]]
    draw: Callable[[list[R], list[It], Path], list[str]]
    report: Callable[[list[R]], str]


def _sweep(cmd: SweepCommand[C, R, It], cfg: C, show: bool) -> Sequence[_Outcome[R, It]]:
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
        task = bar.add_task(cmd.name, total=len(cfg.specs()), last="")

        def progress(outcome: _Outcome[R, It]) -> None:
            r = outcome.row
            state = "completed" if r.completed else (r.stopped or "not completed")
            last = (
                f"{r.world} {r.ugvs}+{r.mavs} {cmd.variant(r)} seed {r.seed}: "
                f"{r.total_distance_m:.0f} m, {state}"
            )
            bar.update(task, advance=1, last=last)

        return cmd.sweep(cfg, progress)


def run_sweep_command(cmd: SweepCommand[C, R, It], args: argparse.Namespace) -> int:
    """Run the sweep; write CSV and PNG files under ``--out``; print the table."""
    out: Path = args.out
    try:
        cfg = cmd.config(args)
        check_out_dir(out)
        outcomes = _sweep(cmd, cfg, not args.no_progress)
        rows = [o.row for o in outcomes]
        iterations = [it for o in outcomes for it in o.iterations]
        write_rows(out / f"{cmd.name}_runs.csv", as_dicts(rows))
        if iterations:
            write_rows(out / f"{cmd.name}_iterations.csv", as_dicts(iterations))
        write_rows(out / f"{cmd.name}_summary.csv", cmd.summarise(rows))
        write_rows(out / f"{cmd.name}_compare.csv", cmd.compare(rows))
        notes = cmd.draw(rows, iterations, out)
    except ERRORS as exc:
        return fail(cmd.prog, exc)
    except OSError as exc:
        return fail(cmd.prog, f"cannot write under {out}: {exc.strerror}")
    print(cmd.report(rows))
    for note in notes:
        print(note)
    print(f"wrote CSV and PNG files under {out}")
    return 0
