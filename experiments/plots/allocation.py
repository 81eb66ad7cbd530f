"""Pictures of the allocation experiment in the manner of Dewan et al. 2013 Fig. 4.

* :func:`plot_distance`: (a)-(c), distance per agent against the number of agents, one
  panel per world, one line per allocator (mean over seeds, bars: one standard deviation);
* :func:`plot_time`: (d)-(f), computation time per iteration against the number of agents:
  the allocator alone (top) and the coordinator's whole planning step (bottom; the paper's
  time includes path planning, §VI-B);
* :func:`plot_time_vs_frontiers`: (g), allocator time per iteration against the number of
  floor frontiers in that iteration (the paper varies the cluster bound instead);
* :func:`plot_relaxed`: (h)-(i), constraints on vs relaxed, when the relaxed variants ran.

Allocators keep one colour in every picture (the paper: IP red, incremental blue).
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from pathlib import Path

from experiments.allocation_rows import IterationRow, RunRow
from experiments.plots import agent_colour, new_figure, save_figure
from experiments.plots.sweep import AGENTS_AXIS, dress, mean_curve, panels

__all__ = ["plot_distance", "plot_relaxed", "plot_time", "plot_time_vs_frontiers"]

_COLOURS = {
    "ip": "tab:red",
    "incremental": "tab:blue",
    "nearest": "tab:gray",
    "ip-relaxed": "tab:orange",
    "incremental-relaxed": "tab:cyan",
}


def _colour(allocator: str, index: int) -> str:
    return _COLOURS.get(allocator, agent_colour(index))


def _worlds(rows: Sequence[RunRow]) -> list[str]:
    return list(dict.fromkeys(r.world for r in rows))


def _allocators(rows: Sequence[RunRow]) -> list[str]:
    return list(dict.fromkeys(r.allocator for r in rows))


def _ran(rows: Sequence[RunRow]) -> list[RunRow]:
    return [r for r in rows if r.stopped != "error"]


def _by_world(
    rows: Sequence[RunRow], allocators: Sequence[str], field: str, ylabel: str, path: Path
) -> Path:
    rows = _ran(rows)
    worlds = _worlds(rows)
    fig, axes = panels(len(worlds), width_in=4.2, height_in=3.6)
    for ax, world in zip(axes, worlds, strict=True):
        for i, allocator in enumerate(allocators):
            sel = [r for r in rows if r.world == world and r.allocator == allocator]
            if sel:
                slot = (i, len(allocators))
                mean_curve(ax, sel, field, allocator, _colour(allocator, i), slot=slot)
        dress(ax, title=f"{world} ({rows[0].mavs} MAVs)", xlabel=AGENTS_AXIS, ylabel=ylabel)
    return save_figure(fig, path, dpi=100)


def plot_distance(rows: Sequence[RunRow], path: Path) -> Path:
    """Fig. 4(a)-(c): distance per agent against agents, per world, one line per allocator."""
    return _by_world(
        rows, _allocators(rows), "distance_per_agent_m", "distance per agent [m]", path
    )


def plot_time(rows: Sequence[RunRow], path: Path) -> Path:
    """Fig. 4(d)-(f): median time per iteration against agents: allocator, then planning."""
    rows = _ran(rows)
    worlds, allocators = _worlds(rows), _allocators(rows)
    fig, first = new_figure(4.2 * len(worlds), 6.6)
    first.remove()
    grid = fig.subplots(2, len(worlds), squeeze=False)
    fields = (
        ("allocation_time_median_s", "allocator time / iteration [s]"),
        ("planning_time_median_s", "planning time / iteration [s]"),
    )
    for col, world in enumerate(worlds):
        for row_i, (field, label) in enumerate(fields):
            ax = grid[row_i][col]
            for i, allocator in enumerate(allocators):
                sel = [r for r in rows if r.world == world and r.allocator == allocator]
                if sel:
                    slot = (i, len(allocators))
                    mean_curve(ax, sel, field, allocator, _colour(allocator, i), slot=slot)
            dress(ax, title=world, xlabel=AGENTS_AXIS, ylabel=label, log=True)
    return save_figure(fig, path, dpi=100)


def plot_time_vs_frontiers(iterations: Sequence[IterationRow], path: Path) -> Path:
    """Fig. 4(g): allocator time per iteration against that iteration's floor frontiers, one
    panel per number of agents (dots: iterations of every world and seed; line: median per
    frontier count), one colour per allocator."""
    counts = sorted({r.agents for r in iterations})
    fig, axes = panels(len(counts), width_in=4.2, height_in=4.0)
    allocators = list(dict.fromkeys(r.allocator for r in iterations))
    for ax, agents in zip(axes, counts, strict=True):
        for i, allocator in enumerate(allocators):
            sel = [r for r in iterations if r.allocator == allocator and r.agents == agents]
            if not sel:
                continue
            colour = _colour(allocator, i)
            xs = [r.frontiers for r in sel]
            ys = [max(r.allocation_time_s, 1e-6) for r in sel]
            ax.scatter(xs, ys, s=6, alpha=0.3, color=colour)
            fs = sorted(set(xs))
            med = [statistics.median(y for x, y in zip(xs, ys, strict=True) if x == f) for f in fs]
            ax.plot(fs, med, "-", color=colour, label=f"{allocator} (median)")
        dress(
            ax,
            title=f"{agents} agents",
            xlabel="floor frontiers in the iteration",
            ylabel="allocator time (build + solve) [s]",
            log=True,
        )
    return save_figure(fig, path, dpi=100)


def plot_relaxed(rows: Sequence[RunRow], path: Path) -> Path | None:
    """Fig. 4(h)-(i): ip vs ip-relaxed and ip-relaxed vs incremental-relaxed, distance per
    agent; None (nothing drawn) unless ``ip-relaxed`` ran with ``ip``."""
    present = set(_allocators(rows))
    if not {"ip", "ip-relaxed"} <= present:
        return None
    pairs = [a for a in ("ip", "ip-relaxed", "incremental", "incremental-relaxed") if a in present]
    return _by_world(rows, pairs, "distance_per_agent_m", "distance per agent [m]", path)
