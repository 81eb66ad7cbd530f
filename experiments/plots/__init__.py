"""The one plotting module of tandem: shared figure style, one submodule per result family.

Every picture is drawn here from a result's own data (``to_dict()``/rows); commands only
choose where to write. matplotlib is imported lazily and always with the Agg backend, so
no plot needs a screen.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["agent_colour", "new_figure", "save_figure"]

#: Colours per agent, in agent-id order, the same in every picture (matplotlib's tab10).
_PALETTE = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)


def agent_colour(index: int) -> str:
    """The colour of the ``index``-th agent (sorted by id), cycling after ten."""
    return _PALETTE[index % len(_PALETTE)]


def new_figure(width_in: float = 6.4, height_in: float = 4.8) -> tuple[Figure, Any]:
    """A figure and one axes on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(width_in, height_in))
    return fig, ax


def save_figure(fig: Figure, path: Path, *, dpi: int = 150) -> Path:
    """Write a figure as PNG (creating the folder) and free it; returns the path."""
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, bbox_inches="tight")  # legends outside the axes stay whole
    plt.close(fig)
    return path
