"""The picture of an exploration run: the fused map, each agent's path and start, frontiers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from coordinator.services.exploration import RunResult
from coordinator.services.team import natural_key
from experiments.plots import agent_colour, new_figure, save_figure
from protocol.grid import FREE, OCCUPIED
from protocol.messages import DETECTED as _DETECTED

__all__ = ["draw_map"]

_UNKNOWN_GREY = 0.75
#: Elevated surfaces mapped from above (tan) and detected by sonar only (light orange).
_SURFACE_COLOUR = (0.82, 0.67, 0.45)
_DETECTED_COLOUR = (1.0, 0.85, 0.6)
#: Agents named in the legend; larger fleets get a "+N more" entry so the legend stays short.
_MAX_LEGEND_AGENTS = 12


def draw_map(result: RunResult, summary: dict[str, Any], path: Path) -> Path:
    """Draw ``result``'s final map with paths, starts, ends and frontiers left; write a PNG.

    Paths are drawn widest first and narrowest last, so a robot that drove the same corridor
    as another still shows as a coloured border around it.
    """
    from matplotlib.patches import Patch
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    geo = result.geometry
    image = np.full((*result.cells.shape, 3), _UNKNOWN_GREY)
    image[result.cells == FREE] = 1.0
    image[result.cells == OCCUPIED] = 0.0
    width_m, height_m = geo.width * geo.resolution_m, geo.height * geo.resolution_m
    extent = (geo.origin_x_m, geo.origin_x_m + width_m, geo.origin_y_m, geo.origin_y_m + height_m)
    elevated = result.elevated_cells
    shows_elevated = elevated is not None and bool((elevated >= _DETECTED).any())
    if elevated is not None and shows_elevated:
        # The elevated layer over the floor: surfaces mapped by the MAVs, and the ones their
        # sonar found but nobody mapped yet (Dewan et al. 2013 §III-B).
        image[elevated == OCCUPIED] = _SURFACE_COLOUR
        image[elevated == _DETECTED] = _DETECTED_COLOUR
    fig, ax = new_figure(9.0, min(12.0, 7.0 * height_m / max(width_m, 1e-9) + 1.0))
    ax.imshow(image, origin="lower", extent=extent, interpolation="nearest")
    handles: list[Any] = [
        Patch(facecolor="white", edgecolor="k", label="free"),
        Patch(facecolor="black", label="occupied"),
        Patch(facecolor=str(_UNKNOWN_GREY), label="unknown"),
    ]
    if elevated is not None and shows_elevated:
        handles.append(Patch(facecolor=_SURFACE_COLOUR, label="elevated: mapped"))
        if bool((elevated == _DETECTED).any()):
            handles.append(Patch(facecolor=_DETECTED_COLOUR, label="elevated: detected"))
    if result.frontier_cells.size:
        fx = geo.origin_x_m + (result.frontier_cells[:, 0] + 0.5) * geo.resolution_m
        fy = geo.origin_y_m + (result.frontier_cells[:, 1] + 0.5) * geo.resolution_m
        handles.append(ax.scatter(fx, fy, s=2, c="tab:red", label="frontier left"))
    # In the order of the table (ugv2 before ugv10), so the legend names the first robots.
    records = sorted(result.agents.values(), key=lambda r: natural_key(r.agent_id))
    count = len(records)
    named = 0
    for index, record in enumerate(records):
        colour = agent_colour(index)
        width = 1.0 + 3.0 * (count - 1 - index) / max(count - 1, 1)
        label = record.agent_id
        flying = record.kind == "mav"
        line = np.concatenate(record.path) if record.path else np.zeros((0, 2))
        if line.size:
            (drawn,) = ax.plot(
                line[:, 0],
                line[:, 1],
                lw=1.2 if flying else width,
                ls="--" if flying else "-",
                color=colour,
                label=f"{label} (MAV)" if flying else label,
            )
            ax.plot(*line[-1], marker="s", ms=6, mec="k", color=colour, ls="")
            if named < _MAX_LEGEND_AGENTS:
                handles.append(drawn)
                named += 1
        if record.start_xy is not None:
            ax.plot(*record.start_xy, marker="o", ms=7, mec="k", color=colour, ls="")
    if count > named:
        handles.append(Patch(facecolor="none", edgecolor="none", label=f"+{count - named} more"))
    (start,) = ax.plot([], [], ls="", marker="o", mec="k", color="w", label="start")
    (end,) = ax.plot([], [], ls="", marker="s", mec="k", color="w", label="end")
    handles += [start, end]
    bar_m = _scale_length(width_m)
    ax.add_artist(
        AnchoredSizeBar(ax.transData, bar_m, f"{bar_m:g} m", "lower left", frameon=True, pad=0.4)
    )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    coverage = summary["coverage"]
    title = (
        f"{summary['world']}: {summary['iterations']} iterations, "
        f"{summary['total_distance_m']:.1f} m, floor coverage {coverage['floor']:.1%}"
    )
    if coverage.get("elevated") is not None:
        title += f", elevated {coverage['elevated']:.1%}"
    ax.set_title(title)
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    return save_figure(fig, path, dpi=110)


def _scale_length(width_m: float) -> float:
    """A round length (1, 2 or 5 x 10^k m) near a fifth of the map's width."""
    target = max(width_m / 5.0, 1e-3)
    power = 10.0 ** np.floor(np.log10(target))
    for step in (5.0, 2.0, 1.0):
        if step * power <= target:
            return float(step * power)
    return float(power)
