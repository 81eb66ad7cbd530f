"""What a user sees after an exploration run: summary.json, map.png and a table."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from coordinator.services.exploration import RunResult
from gridmap.occupancy import OccupancyMap, reachable_free
from protocol.grid import FREE, OCCUPIED, UNKNOWN


def _stats(values: list[float]) -> dict[str, float]:
    if not values:
        return {"median": 0.0, "p95": 0.0, "max": 0.0}
    arr = np.asarray(values)
    return {
        "median": float(np.median(arr)),
        "p95": float(np.percentile(arr, 95)),
        "max": float(arr.max()),
    }


def floor_coverage(result: RunResult, truth: OccupancyMap) -> float:
    """Known free floor / free floor reachable from the start points, in [0, 1]."""
    starts = [r.start_xy for r in result.agents.values() if r.start_xy is not None]
    cells = [truth.geometry.world_to_cell(x, y) for x, y in starts]
    reachable = reachable_free(truth, cells)
    total = int(reachable.sum())
    if total == 0:
        return 0.0
    known = int(np.count_nonzero((result.cells == FREE) & reachable))
    return known / total


def build_summary(
    result: RunResult, truth: OccupancyMap, *, world: str, seed: int, allocator: str
) -> dict[str, Any]:
    """The summary.json document (field names are part of the interface)."""
    agents = [
        {"id": r.agent_id, "kind": r.kind, "distance_m": round(r.distance_m, 6)}
        for r in result.agents.values()
    ]
    return {
        "world": world,
        "seed": seed,
        "allocator": allocator,
        "completed": result.completed,
        "iterations": result.iterations,
        "total_distance_m": round(sum(r.distance_m for r in result.agents.values()), 6),
        "agents": agents,
        "coverage": {"floor": floor_coverage(result, truth)},
        "iteration_time_s": _stats(result.iteration_times_s),
        "allocation_time_s": _stats(result.allocation_times_s),
        "wall_time_s": result.wall_time_s,
        "rejected_messages": dict(result.rejected),
    }


def write_outputs(summary: dict[str, Any], result: RunResult, out_dir: Path) -> tuple[Path, Path]:
    """Write ``summary.json`` and ``map.png``; return their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    summary_path = out_dir / "summary.json"
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    geo = result.geometry
    image = np.full((*result.cells.shape, 3), 0.75)
    image[result.cells == FREE] = 1.0
    image[result.cells == OCCUPIED] = 0.0
    image[result.cells == UNKNOWN] = 0.75
    extent = (
        geo.origin_x_m,
        geo.origin_x_m + geo.width * geo.resolution_m,
        geo.origin_y_m,
        geo.origin_y_m + geo.height * geo.resolution_m,
    )
    fig, ax = plt.subplots(figsize=(8, 8 * geo.height / max(geo.width, 1) + 0.5))
    ax.imshow(image, origin="lower", extent=extent, interpolation="nearest")
    if result.frontier_cells.size:
        fx = geo.origin_x_m + (result.frontier_cells[:, 0] + 0.5) * geo.resolution_m
        fy = geo.origin_y_m + (result.frontier_cells[:, 1] + 0.5) * geo.resolution_m
        ax.scatter(fx, fy, s=2, c="tab:red", label="frontier left")
    for record in result.agents.values():
        if record.path:
            path = np.concatenate(record.path)
            (line,) = ax.plot(path[:, 0], path[:, 1], lw=1.2, label=record.agent_id)
            colour = line.get_color()
        else:
            colour = "k"
        if record.start_xy is not None:
            ax.plot(*record.start_xy, marker="o", ms=7, mec="k", color=colour)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(
        f"{summary['world']}: {summary['iterations']} iterations, "
        f"{summary['total_distance_m']:.1f} m, floor coverage {summary['coverage']['floor']:.1%}"
    )
    ax.legend(loc="upper right", fontsize=8)
    map_path = out_dir / "map.png"
    fig.savefig(map_path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return summary_path, map_path


def print_table(summary: dict[str, Any]) -> None:
    """Print the summary as a table."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"tandem explore — {summary['world']} (seed {summary['seed']})")
    table.add_column("agent")
    table.add_column("kind")
    table.add_column("distance [m]", justify="right")
    for agent in summary["agents"]:
        table.add_row(agent["id"], agent["kind"], f"{agent['distance_m']:.2f}")
    table.add_section()
    table.add_row("total", "", f"{summary['total_distance_m']:.2f}")
    console = Console()
    console.print(table)
    it = summary["iteration_time_s"]
    console.print(
        f"completed: {summary['completed']}  iterations: {summary['iterations']}  "
        f"floor coverage: {summary['coverage']['floor']:.1%}  "
        f"iteration median/p95: {it['median'] * 1e3:.1f}/{it['p95'] * 1e3:.1f} ms  "
        f"wall: {summary['wall_time_s']:.1f} s"
    )
