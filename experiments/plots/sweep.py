"""What the sweeps' pictures share: one panel per world, curves over the number of agents.

Used by :mod:`experiments.plots.allocation` (Dewan et al. 2013 Fig. 4) and
:mod:`experiments.plots.teams` (Fig. 5): each draws one line per variant (allocator, mode).
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol

from experiments.plots import new_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["AGENTS_AXIS", "DODGE_AGENTS", "dress", "mean_curve", "panels"]

#: The x axis of every curve over agents.
AGENTS_AXIS = "number of agents (UGVs + MAVs)"


class _Row(Protocol):
    @property
    def agents(self) -> int: ...


def panels(count: int, *, width_in: float, height_in: float) -> tuple[Figure, list[Any]]:
    """A figure of ``count`` panels side by side, each ``width_in`` wide."""
    fig, first = new_figure(width_in * count, height_in)
    first.remove()  # one panel per world replaces the single axes
    return fig, list(fig.subplots(1, count, squeeze=False)[0])


#: How far apart (in agents) the curves of one panel are drawn, so that equal values (two
#: modes that drove the same distance) stay visible side by side instead of one on the other.
DODGE_AGENTS = 0.1


def mean_curve(
    ax: Any,
    rows: Sequence[_Row],
    field: str,
    label: str,
    colour: str,
    *,
    slot: tuple[int, int] = (0, 1),
) -> None:
    """Mean of ``field`` over seeds per agent count, bars one standard deviation.

    ``slot``: (this curve's index, the panel's number of curves); the curves are drawn
    :data:`DODGE_AGENTS` apart around each agent count, whose tick stays where it is.
    """
    xs = sorted({r.agents for r in rows})
    vals = [[float(getattr(r, field)) for r in rows if r.agents == x] for x in xs]
    mean = [statistics.fmean(v) for v in vals]
    err = [statistics.stdev(v) if len(v) > 1 else 0.0 for v in vals]
    index, count = slot
    shift = (index - (count - 1) / 2) * DODGE_AGENTS
    drawn = [x + shift for x in xs]
    ax.errorbar(drawn, mean, yerr=err, fmt="-o", capsize=3, color=colour, label=label)
    ax.set_xticks(xs)
    # Half an agent around the counts at least: one count alone would otherwise stretch the
    # curves' small offsets across the whole panel.
    lo, hi = ax.get_xlim()
    ax.set_xlim(min(lo, xs[0] - 0.5), max(hi, xs[-1] + 0.5))


def dress(ax: Any, *, title: str, xlabel: str, ylabel: str, log: bool = False) -> None:
    """Title, axis labels, a small legend and, with ``log``, a log-scale y axis."""
    if log:
        ax.set_yscale("log")
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7)
