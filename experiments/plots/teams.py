"""Pictures of the team-mode experiment in the manner of Dewan et al. 2013 Fig. 5.

* :func:`plot_distance`: (a), total distance against the number of agents, one panel per
  world, one line per mode (mean over seeds, bars: one standard deviation);
* :func:`plot_time`: (b), the median allocation time per iteration (IP build + solve, summed
  over teams) against the number of agents, log scale;
* :func:`plot_time_per_iteration`: allocation time of every iteration against the number
  of teams in it, one panel per world.

The paper draws teams in blue and the original formulation in red; comm loss is orange.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from experiments.plots import agent_colour, save_figure
from experiments.plots.sweep import AGENTS_AXIS, dress, mean_curve, panels
from experiments.teams_rows import IterationRow, RunRow

__all__ = ["plot_distance", "plot_time", "plot_time_per_iteration"]

_COLOURS = {"centralized": "tab:red", "teams": "tab:blue", "teams-loss": "tab:orange"}


def _colour(mode: str, index: int) -> str:
    return _COLOURS.get(mode, agent_colour(index))


def _label(rows: Sequence[RunRow], mode: str) -> str:
    sel = next(r for r in rows if r.mode == mode)
    return f"{mode} (teams {sel.teams}, comm {sel.comm})"


def _by_world(rows: Sequence[RunRow], field: str, ylabel: str, path: Path, log: bool) -> Path:
    rows = [r for r in rows if r.stopped != "error"]
    worlds = list(dict.fromkeys(r.world for r in rows))
    modes = list(dict.fromkeys(r.mode for r in rows))
    fig, axes = panels(max(len(worlds), 1), width_in=4.6, height_in=3.8)
    for ax, world in zip(axes, worlds, strict=False):
        for i, mode in enumerate(modes):
            sel = [r for r in rows if r.world == world and r.mode == mode]
            if not sel:
                continue
            label, colour = _label(rows, mode), _colour(mode, i)
            mean_curve(ax, sel, field, label, colour, slot=(i, len(modes)))
        title = f"{world} ({rows[0].mavs} MAVs)"
        dress(ax, title=title, xlabel=AGENTS_AXIS, ylabel=ylabel, log=log)
    return save_figure(fig, path, dpi=100)


def plot_distance(rows: Sequence[RunRow], path: Path) -> Path:
    """Fig. 5(a): total distance of the fleet against agents, per world, one line per mode."""
    return _by_world(rows, "total_distance_m", "total distance travelled [m]", path, log=False)


def plot_time(rows: Sequence[RunRow], path: Path) -> Path:
    """Fig. 5(b): median allocation time per iteration against agents, one line per mode."""
    return _by_world(
        rows, "allocation_time_median_s", "allocation time / iteration [s]", path, log=True
    )


def plot_time_per_iteration(iterations: Sequence[IterationRow], path: Path) -> Path:
    """Every iteration's allocation time against its number of teams, per world and mode."""
    worlds = list(dict.fromkeys(i.world for i in iterations))
    modes = list(dict.fromkeys(i.mode for i in iterations))
    fig, axes = panels(max(len(worlds), 1), width_in=4.6, height_in=3.8)
    for ax, world in zip(axes, worlds, strict=False):
        for k, mode in enumerate(modes):
            sel = [i for i in iterations if i.world == world and i.mode == mode]
            if not sel:
                continue
            # Spread the modes a little sideways so their points do not hide each other.
            xs = [i.team_count + (k - (len(modes) - 1) / 2) * 0.12 for i in sel]
            ax.scatter(
                xs, [max(i.allocation_time_s, 1e-6) for i in sel], s=9, alpha=0.5,
                color=_colour(mode, k), label=mode,
            )  # fmt: skip
        ax.set_xticks(sorted({i.team_count for i in iterations if i.world == world}))
        dress(
            ax,
            title=world,
            xlabel="teams in the iteration",
            ylabel="allocation time of the iteration [s]",
            log=True,
        )
    return save_figure(fig, path, dpi=100)
