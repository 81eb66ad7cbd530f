"""``tandem-sim experiment watchman``: thesis Fig. 2.3 and Table 2.1, as CSV + PNG.

Writes under ``--out``: ``fig2_3.csv`` (one row per instance), ``fig2_3_summary.csv``
(mean/min/max over seeds), ``fig2_3.png`` (the four panels of the thesis figure),
``table2_1.csv``, ``table2_1_summary.csv`` and ``table2_1.png`` (time by method, with
the thesis's times), and prints both tables next to the thesis's numbers.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

from cli.common import HelpFormatter, fail
from coordinator.errors import CoordinatorError
from coordinator.watchman import DepotMode
from experiments.errors import ExperimentError
from experiments.plots.watchman import plot_sweeps, plot_table
from experiments.tables import as_dicts, write_rows
from experiments.watchman import (
    QUICK,
    ExperimentConfig,
    MethodRow,
    SweepRow,
    run_sweeps,
    run_table,
)
from experiments.watchman_summary import (
    summarise_sweeps,
    summarise_table,
    sweep_report,
    table_report,
)
from gridmap.errors import GridMapError

__all__ = ["register", "run"]


def _ints(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}"
        ) from None
    if not values:
        raise argparse.ArgumentTypeError("give at least one integer")
    return values


PROG = "tandem-sim experiment watchman"


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``watchman`` to the ``experiment`` sub-commands."""
    p = subparsers.add_parser(
        "watchman",
        help="thesis Fig. 2.3 (cost/time vs robots and targets) and Table 2.1 (time by method)",
        description="Thesis Fig. 2.3 and Table 2.1 on seeded random instances, as CSV and PNG.",
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "--out", type=Path, default=Path("out/experiment-watchman"), help="folder for the results"
    )
    p.add_argument("--seeds", type=int, default=None, help="instances per setting (default 5)")
    p.add_argument("--robots", type=_ints, default=None, help="Fig. 2.3(a) (default 1,2,3,4)")
    p.add_argument("--targets", type=_ints, default=None, help="Fig. 2.3(b) (default 5,10,15,20)")
    p.add_argument("--viewpoints", type=int, default=None, help="|V|, a grid nx*ny (default 20)")
    p.add_argument(
        "--fixed-targets", type=int, default=None, help="|X| of Fig. 2.3(a), Table 2.1 (10)"
    )
    p.add_argument("--fixed-robots", type=int, default=None, help="robots of Fig. 2.3(b) (3)")
    p.add_argument(
        "--depots",
        choices=[m.value for m in DepotMode],
        default=DepotMode.INTERCHANGEABLE.value,
        help="depot scenario of every instance (thesis §2.4)",
    )
    p.add_argument("--time-limit", type=float, default=None, help="exact solver limit, s (30)")
    p.add_argument("--heuristic-time", type=float, default=None, help="OR-Tools time, s (2)")
    p.add_argument("--skip-table", action="store_true", help="only Fig. 2.3")
    p.add_argument("--skip-figure", action="store_true", help="only Table 2.1")
    p.add_argument("--quick", action="store_true", help="tiny sizes (explicit flags still win)")
    p.set_defaults(func=run)


def _config(args: argparse.Namespace) -> ExperimentConfig:
    given: dict[str, Any] = {
        "seeds": args.seeds,
        "robots": args.robots,
        "targets": args.targets,
        "viewpoints": args.viewpoints,
        "fixed_targets": args.fixed_targets,
        "fixed_robots": args.fixed_robots,
        "time_limit_s": args.time_limit,
        "heuristic_s": args.heuristic_time,
    }
    base = QUICK if args.quick else ExperimentConfig()
    cfg = dataclasses.replace(base, depots=DepotMode(args.depots))
    return dataclasses.replace(cfg, **{k: v for k, v in given.items() if v is not None})


def run(args: argparse.Namespace) -> int:
    """Run the experiments; write CSV and PNG files under ``--out``."""
    out: Path = args.out
    sweeps: list[SweepRow] = []
    table: list[MethodRow] = []
    try:
        cfg = _config(args)
        if not args.skip_figure:
            sweeps = run_sweeps(cfg, progress=print)
            write_rows(out / "fig2_3.csv", as_dicts(sweeps))
            write_rows(out / "fig2_3_summary.csv", summarise_sweeps(sweeps))
            plot_sweeps(sweeps, out / "fig2_3.png")
        if not args.skip_table:
            table = run_table(cfg, progress=print)
            write_rows(out / "table2_1.csv", as_dicts(table))
            write_rows(out / "table2_1_summary.csv", summarise_table(table))
            plot_table(table, out / "table2_1.png")
    except (ExperimentError, CoordinatorError, GridMapError) as exc:
        return fail(PROG, exc)
    except OSError as exc:
        return fail(PROG, f"cannot write under {out}: {exc.strerror}")
    if sweeps:
        print("\n" + sweep_report(sweeps))
    if table:
        print("\n" + table_report(table))
    print(f"wrote CSV and PNG files under {out}")
    return 0
