"""``tandem-sim experiment-watchman``: thesis Fig. 2.3 and Table 2.1, as CSV + PNG.

Writes under ``--out``: ``fig2_3.csv`` (one row per instance), ``fig2_3_summary.csv``
(mean/min/max over seeds), ``fig2_3.png`` (the four panels of the thesis figure),
``table2_1.csv``, ``table2_1_summary.csv`` and ``table2_1.png`` (time by method, with
the thesis's times), and prints both tables next to the thesis's numbers.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

from coordinator.errors import CoordinatorError
from coordinator.watchman import DepotMode
from experiments.watchman import (
    THESIS_TABLE_2_1,
    ExperimentConfig,
    MethodRow,
    SweepRow,
    as_dicts,
    run_sweeps,
    run_table,
    summarise_sweeps,
    summarise_table,
    write_rows,
)
from gridmap.errors import GridMapError
from sims.errors import SimError

__all__ = ["register", "run"]

#: ``--quick``: a smoke run of a few seconds per setting.
QUICK = ExperimentConfig(
    seeds=2,
    robots=(1, 2),
    targets=(2, 4),
    viewpoints=9,
    fixed_targets=3,
    fixed_robots=2,
    time_limit_s=10.0,
    heuristic_s=0.3,
)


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


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``experiment-watchman`` sub-command."""
    p = subparsers.add_parser(
        "experiment-watchman",
        help="thesis Fig. 2.3 (cost/time vs robots and targets) and Table 2.1 (time by method)",
    )
    p.add_argument("--out", type=Path, default=Path("out/experiment-watchman"))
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


def _pyplot() -> ModuleType:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _plot_figure(rows: Sequence[SweepRow], path: Path) -> None:
    """Fig. 2.3: dots per trial, mean curve with min/max bars; exact MILP times."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(9, 7))
    panels = (("robots", "robots"), ("targets", "targets"))
    for col, (sweep, key) in enumerate(panels):
        sel = [r for r in rows if r.sweep == sweep]
        xs = sorted({getattr(r, key) for r in sel})
        for row, (field, label) in enumerate(
            (("exact_cost", "total tour length (m)"), ("exact_time_s", "exact solve time (s)"))
        ):
            ax = axes[row][col]
            vals = [[getattr(r, field) for r in sel if getattr(r, key) == x] for x in xs]
            mean = [sum(v) / len(v) for v in vals]
            err = [[m - min(v) for m, v in zip(mean, vals, strict=True)]]
            err.append([max(v) - m for m, v in zip(mean, vals, strict=True)])
            ax.errorbar(xs, mean, yerr=err, fmt="-o", capsize=3, label="exact MILP, min/mean/max")
            trials = ([getattr(r, key) for r in sel], [getattr(r, field) for r in sel])
            ax.plot(*trials, "k.", ms=4, alpha=0.6, zorder=3, label="trials")
            ax.set_xticks(xs)
            if field == "exact_cost":
                hmean = [
                    sum(r.heuristic_cost for r in sel if getattr(r, key) == x)
                    / sum(getattr(r, key) == x for r in sel)
                    for x in xs
                ]
                ax.plot(xs, hmean, "--", label="OR-Tools (mean)")
            fixed = f"{sel[0].targets} targets" if sweep == "robots" else f"{sel[0].robots} robots"
            ax.set_title(f"({'ab'[col] if row == 0 else 'cd'[col]}) {fixed}")
            ax.set_xlabel(f"number of {key}")
            ax.set_ylabel(label)
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _thesis_name(reduction: str, solver: str) -> str:
    return solver if reduction == "-" else f"{reduction} + {solver}"


def _plot_table(rows: Sequence[MethodRow], path: Path) -> None:
    """Table 2.1 as bars: our time by method (mean, min/max) and the thesis's times."""
    plt = _pyplot()
    summary = summarise_table(rows)
    names = [f"{s['method']} ({s['proven']}/{s['trials']} proven)" for s in summary]
    names += [f"thesis: {_thesis_name(r, s)}" for r, s, _ in THESIS_TABLE_2_1]
    mean = [float(str(s["time_s_mean"])) for s in summary] + [t for _, _, t in THESIS_TABLE_2_1]
    lo = [mean[i] - float(str(s["time_s_min"])) for i, s in enumerate(summary)]
    hi = [float(str(s["time_s_max"])) - mean[i] for i, s in enumerate(summary)]
    pad = [0.0] * len(THESIS_TABLE_2_1)
    fig, ax = plt.subplots(figsize=(9, 4))
    colors = ["tab:blue"] * len(summary) + ["tab:gray"] * len(THESIS_TABLE_2_1)
    ax.barh(names, mean, xerr=[lo + pad, hi + pad], color=colors, capsize=3)
    ax.set_xscale("log")
    ax.set_xlabel("solve time (s), log scale")
    r0 = rows[0]
    ax.set_title(
        f"Table 2.1: ours at |V| = {r0.viewpoints}, |X| = {r0.targets}, {r0.robots} robot(s); "
        "thesis at |V| = 20, |X| = 10"
    )
    ax.invert_yaxis()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _print_figure(rows: Sequence[SweepRow]) -> None:
    print("\nFig. 2.3 (thesis: plotted only, no numbers in the text; 10 targets for (a),")
    print("3 robots for (b), times of Noon-Bean + Concorde (BFS); ours: exact MILP times)")
    print(
        "sweep    m  |X| runs  exact length mean [min-max]   time (s) [min-max]   proven  heur=opt"
    )
    for s in summarise_sweeps(rows):
        print(
            f"{s['sweep']:<7} {s['robots']:>2} {s['targets']:>4} {s['trials']:>4}  "
            f"{_f(s['exact_cost_mean']):>7} [{_f(s['exact_cost_min'])}-{_f(s['exact_cost_max'])}]"
            f"   {_f(s['exact_time_s_mean'], 2):>6} [{_f(s['exact_time_s_min'], 2)}-"
            f"{_f(s['exact_time_s_max'], 2)}]   {s['exact_proven']}/{s['trials']}"
            f"   {s['heuristic_optimal']}/{s['exact_proven']}"
        )


def _print_table(rows: Sequence[MethodRow]) -> None:
    r0 = rows[0]
    print(f"\nTable 2.1 (|V| = {r0.viewpoints}, |X| = {r0.targets}, {r0.robots} robot(s))")
    thesis = [f"{_thesis_name(r, s)}: {t:g} s" for r, s, t in THESIS_TABLE_2_1]
    print("thesis Table 2.1: " + "; ".join(thesis))
    print("method             runs nodes  time s mean [min-max]   proven  worst excess  thesis row")
    for s in summarise_table(rows):
        excess = float(str(s["max_excess_over_optimum"]))
        shown = "n/a" if math.isnan(excess) else f"{100 * excess:.2f}%"
        print(
            f"{s['method']:<18} {s['trials']:>3} {_f(s['nodes_mean'], 0):>5}   "
            f"{_f(s['time_s_mean'], 2):>6} "
            f"[{_f(s['time_s_min'], 2)}-{_f(s['time_s_max'], 2)}]   "
            f"{s['proven']}/{s['trials']}     {shown:>7}     {s['thesis_counterpart']}"
        )


def _f(value: object, digits: int = 3) -> str:
    return f"{float(str(value)):.{digits}f}"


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
            _plot_figure(sweeps, out / "fig2_3.png")
        if not args.skip_table:
            table = run_table(cfg, progress=print)
            write_rows(out / "table2_1.csv", as_dicts(table))
            write_rows(out / "table2_1_summary.csv", summarise_table(table))
            _plot_table(table, out / "table2_1.png")
    except (SimError, CoordinatorError, GridMapError) as exc:
        print(f"experiment-watchman: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"experiment-watchman: cannot write under {out}: {exc.strerror}", file=sys.stderr)
        return 2
    if sweeps:
        _print_figure(sweeps)
    if table:
        _print_table(table)
    print(f"wrote CSV and PNG files under {out}")
    return 0
