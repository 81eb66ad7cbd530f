"""The picture of an exploration run: the fused map, each agent's path and start, frontiers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from coordinator.services.exploration import RunResult
from experiments.plots import agent_colour, new_figure, save_figure
from protocol.grid import FREE, OCCUPIED

__all__ = ["draw_map"]

_UNKNOWN_GREY = 0.75


def draw_map(result: RunResult, summary: dict[str, Any], path: Path) -> Path:
    """Draw ``result``'s final map with paths, starts and the frontiers left; write a PNG."""
    geo = result.geometry
    image = np.full((*result.cells.shape, 3), _UNKNOWN_GREY)
    image[result.cells == FREE] = 1.0
    image[result.cells == OCCUPIED] = 0.0
    extent = (
        geo.origin_x_m,
        geo.origin_x_m + geo.width * geo.resolution_m,
        geo.origin_y_m,
        geo.origin_y_m + geo.height * geo.resolution_m,
    )
    fig, ax = new_figure(8.0, 8.0 * geo.height / max(geo.width, 1) + 0.5)
    ax.imshow(image, origin="lower", extent=extent, interpolation="nearest")
    if result.frontier_cells.size:
        fx = geo.origin_x_m + (result.frontier_cells[:, 0] + 0.5) * geo.resolution_m
        fy = geo.origin_y_m + (result.frontier_cells[:, 1] + 0.5) * geo.resolution_m
        ax.scatter(fx, fy, s=2, c="tab:red", label="frontier left")
    for index, record in enumerate(result.agents.values()):
        colour = agent_colour(index)
        if record.path:
            line = np.concatenate(record.path)
            ax.plot(line[:, 0], line[:, 1], lw=1.2, color=colour, label=record.agent_id)
        if record.start_xy is not None:
            ax.plot(*record.start_xy, marker="o", ms=7, mec="k", color=colour)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(
        f"{summary['world']}: {summary['iterations']} iterations, "
        f"{summary['total_distance_m']:.1f} m, floor coverage {summary['coverage']['floor']:.1%}"
    )
    ax.plot([], [], ls="", marker="o", mec="k", color="w", label="start")
    ax.legend(loc="upper right", fontsize=8)
    return save_figure(fig, path, dpi=110)
