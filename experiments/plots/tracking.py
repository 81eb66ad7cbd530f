"""Pictures of multi-target tracking (thesis ch. 3): a dynamic run, Fig. 3.4 and the h sweep."""

from __future__ import annotations

import statistics
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from experiments.plots import agent_colour, new_figure, save_figure
from experiments.tracking import HRow
from sims.tracking_runs import TrackRun

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_cover", "plot_h_sweep", "plot_track"]


def _panels(fig: Figure, first: Any, count: int) -> list[Any]:
    """``count`` side-by-side axes on ``fig`` in place of ``new_figure``'s single one."""
    first.remove()
    return list(fig.subplots(1, count, squeeze=False)[0])


def plot_track(run: TrackRun, path: Path) -> Path:
    """Targets tracked and predicted covered after every step of a dynamic run."""
    summary = run.to_dict()
    dt_s = run.config.scenario.dt_s
    time_s = [(s.step + 1) * dt_s for s in run.steps]  # counted after the step's move
    fig, ax = new_figure(6.0, 3.5)
    ax.plot(time_s, [s.tracked for s in run.steps], color=agent_colour(0), label="tracked")
    ax.plot(
        time_s,
        [s.predicted_covered for s in run.steps],
        "--",
        color=agent_colour(1),
        label="predicted covered",
    )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("targets [count]")
    ax.set_title(f"{summary['algorithm']}: {summary['robots']} MAVs, {summary['targets']} targets")
    ax.legend()
    return save_figure(fig, path, dpi=100)


def plot_cover(summary: Sequence[Mapping[str, Any]], path: Path) -> Path:
    """Fig. 3.4: min/mean/max targets covered against robots, one panel per (targets, degree).

    ``summary`` holds the rows of ``experiments.tracking.summarise``; the authors' reported
    values are dashed.
    """
    panels = sorted({(int(s["targets"]), int(s["degree"])) for s in summary})
    algorithms = sorted({str(s["algorithm"]) for s in summary})
    fig, first = new_figure(4.0 * len(panels), 3.4)
    for ax, (targets, degree) in zip(_panels(fig, first, len(panels)), panels, strict=True):
        for k, algorithm in enumerate(algorithms):
            pts = [
                s
                for s in summary
                if (s["targets"], s["degree"], s["algorithm"]) == (targets, degree, algorithm)
            ]
            xs = [float(s["robots"]) for s in pts]
            mean = [float(s["covered_mean"]) for s in pts]
            lo = [m - float(s["covered_min"]) for m, s in zip(mean, pts, strict=True)]
            hi = [float(s["covered_max"]) - m for m, s in zip(mean, pts, strict=True)]
            style = "--" if algorithm.startswith("authors") else "-"
            ax.errorbar(
                xs,
                mean,
                yerr=[lo, hi],
                fmt=style + "o",
                ms=3,
                capsize=2,
                color=agent_colour(k),
                label=algorithm,
            )
        ax.set_title(f"{targets} targets, degree {degree}")
        ax.set_xlabel("robots [count]")
        ax.set_ylabel("targets covered [count] (min/mean/max)")
        ax.legend(fontsize=7)
    return save_figure(fig, path, dpi=100)


def plot_h_sweep(rows: Sequence[HRow], path: Path) -> Path:
    """Local / optimal coverage, rounds and view share against h (``HRow`` rows)."""
    hs = sorted({r.h for r in rows})
    ratio = [
        sum(r.local_covered for r in rows if r.h == h)
        / max(1, sum(r.optimal_covered for r in rows if r.h == h))
        for h in hs
    ]
    rounds = [max(r.rounds for r in rows if r.h == h) for h in hs]
    share = [statistics.fmean(r.view_share for r in rows if r.h == h) for h in hs]
    fig, first = new_figure(8.0, 3.2)
    a, b = _panels(fig, first, 2)
    a.plot(hs, ratio, "o-", color=agent_colour(0), label="local / optimal")
    a.set_xlabel("h [layers]")
    a.set_ylabel("targets covered, local / optimal [ratio]")
    a.legend(fontsize=7)
    lines = b.plot(hs, rounds, "o-", color=agent_colour(0), label="rounds (3h)")
    b.set_xlabel("h [layers]")
    b.set_ylabel("rounds per step [count]")
    twin = b.twinx()
    lines += twin.plot(hs, share, "s--", color=agent_colour(1), label="view share")
    twin.set_ylabel("robots in view / all robots [ratio]")
    b.legend(lines, [line.get_label() for line in lines], fontsize=7)
    return save_figure(fig, path, dpi=100)
