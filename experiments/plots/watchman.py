"""Pictures of the watchman results: thesis Fig. 2.3, Table 2.1 and an inspection run.

Each function draws from a result's own rows and writes one PNG; robots keep their colour
(``agent_colour``) in every picture.
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from pathlib import Path

from coordinator.services.inspection import InspectionRun
from coordinator.watchman import InspectionProblem, WatchmanPlan
from experiments.plots import agent_colour, new_figure, save_figure
from experiments.watchman import MethodRow, SweepRow
from experiments.watchman_reference import THESIS_TABLE_2_1
from experiments.watchman_summary import summarise_table

__all__ = ["plot_inspection", "plot_sweeps", "plot_table"]

_EXACT, _HEURISTIC, _THESIS = "tab:blue", "tab:orange", "tab:gray"


def plot_sweeps(rows: Sequence[SweepRow], path: Path) -> Path:
    """Fig. 2.3: dots per trial, mean curve with min/max bars; exact MILP times."""
    fig, first = new_figure(9.0, 7.0)
    first.remove()  # the four panels of the thesis figure replace the single axes
    axes = fig.subplots(2, 2)
    panels = (("robots", "robots"), ("targets", "targets"))
    for col, (sweep, key) in enumerate(panels):
        sel = [r for r in rows if r.sweep == sweep]
        xs = sorted({getattr(r, key) for r in sel})
        for row, (field, label) in enumerate(
            (("exact_cost", "total tour length [m]"), ("exact_time_s", "exact solve time [s]"))
        ):
            ax = axes[row][col]
            vals = [[getattr(r, field) for r in sel if getattr(r, key) == x] for x in xs]
            mean = [statistics.fmean(v) for v in vals]
            err = [[m - min(v) for m, v in zip(mean, vals, strict=True)]]
            err.append([max(v) - m for m, v in zip(mean, vals, strict=True)])
            ax.errorbar(
                xs, mean, yerr=err, fmt="-o", capsize=3, color=_EXACT, label="exact MILP, mean"
            )
            trials = ([getattr(r, key) for r in sel], [getattr(r, field) for r in sel])
            ax.plot(*trials, "k.", ms=4, alpha=0.6, zorder=3, label="trials (bars: min-max)")
            ax.set_xticks(xs)
            if field == "exact_cost":
                hmean = [
                    statistics.fmean(r.heuristic_cost for r in sel if getattr(r, key) == x)
                    for x in xs
                ]
                ax.plot(xs, hmean, "--", color=_HEURISTIC, label="OR-Tools, mean")
            fixed = f"{sel[0].targets} targets" if sweep == "robots" else f"{sel[0].robots} robots"
            ax.set_title(f"({'ab'[col] if row == 0 else 'cd'[col]}) {fixed}")
            ax.set_xlabel(f"number of {key}")
            ax.set_ylabel(label)
            ax.legend(fontsize=7)
    return save_figure(fig, path, dpi=100)


def plot_table(rows: Sequence[MethodRow], path: Path) -> Path:
    """Table 2.1 as bars: our time by method (mean, min/max) and the thesis's times."""
    from matplotlib.patches import Patch

    summary = summarise_table(rows)
    names = [f"{s['method']} ({s['proven']}/{s['trials']} proven)" for s in summary]
    names += [f"thesis: {t.label}" for t in THESIS_TABLE_2_1]
    mean = [float(str(s["time_s_mean"])) for s in summary] + [t.time_s for t in THESIS_TABLE_2_1]
    lo = [mean[i] - float(str(s["time_s_min"])) for i, s in enumerate(summary)]
    hi = [float(str(s["time_s_max"])) - mean[i] for i, s in enumerate(summary)]
    pad = [0.0] * len(THESIS_TABLE_2_1)  # the thesis reports one time per row: no bars
    fig, ax = new_figure(9.0, 4.0)
    colours = [_EXACT] * len(summary) + [_THESIS] * len(THESIS_TABLE_2_1)
    ax.barh(names, mean, xerr=[lo + pad, hi + pad], color=colours, capsize=3)
    ax.set_xscale("log")
    ax.set_xlabel("solve time [s], log scale")
    r0 = rows[0]
    ax.set_title(
        f"Table 2.1: ours at |V| = {r0.viewpoints}, |X| = {r0.targets}, {r0.robots} robot(s); "
        "thesis at |V| = 20, |X| = 10"
    )
    ax.invert_yaxis()
    keys = [
        Patch(color=_EXACT, label="ours: mean, bars min-max"),
        Patch(color=_THESIS, label="thesis Table 2.1"),
    ]
    ax.legend(handles=keys, fontsize=8, loc="lower right")
    return save_figure(fig, path, dpi=100)


def plot_inspection(
    problem: InspectionProblem, plan: WatchmanPlan, run: InspectionRun, path: Path
) -> Path:
    """The environment, the targets (seen or not), each robot's viewpoints and travel."""
    fig, ax = new_figure(7.0, 6.0)
    polygon = getattr(problem.environment, "polygon", None)
    if polygon is not None:
        ax.plot(*polygon.exterior.xy, color="k", lw=1)
        for hole in polygon.interiors:
            ax.fill(*hole.xy, color="0.3")
    # Targets are black, never a robot's colour: seen ones as stars, missed ones as crosses.
    seen = run.seen
    for hit, marker, label in ((True, "*", "target, seen"), (False, "X", "target, unseen")):
        pts = [t for i, t in enumerate(problem.targets) if (i in seen) is hit]
        if pts:
            ax.scatter(*zip(*pts, strict=True), marker=marker, s=80, c="k", label=label, zorder=3)
    for r, (agent, outcome) in enumerate(run.robots.items()):
        colour = agent_colour(r)
        if outcome.path_xy.size:
            ax.plot(outcome.path_xy[:, 0], outcome.path_xy[:, 1], lw=1.5, color=colour, label=agent)
        if r < len(plan.tours):
            vx = [problem.viewpoints[v].x_m for v in plan.tours[r]]
            vy = [problem.viewpoints[v].y_m for v in plan.tours[r]]
            ax.scatter(vx, vy, marker="o", s=25, color=colour, edgecolors="k", zorder=4)
    ax.scatter([], [], marker="o", s=25, color="w", edgecolors="k", label="viewpoints")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    total = len(problem.targets)
    ax.set_title(f"planned {plan.total_length:.2f} m, {len(seen)}/{total} targets seen")
    ax.legend(fontsize=8, loc="best")
    return save_figure(fig, path, dpi=110)
