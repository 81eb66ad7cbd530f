"""Timings of the grid hot paths, each against a simple baseline measured in the same run.

* GridPlanner.distances_from (scipy csgraph Dijkstra) vs networkx Dijkstra on the same graph;
* find_frontiers on a half-explored map vs a per-cell Python scan for frontier cells;
* LaserScanner.scan (vectorised grid walk) vs one ray at a time in Python.

Run: ``python benchmarks/bench_planning.py``. Prints milliseconds (best of several runs)
and the speed-up over each baseline.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import networkx as nx
import numpy as np
import numpy.typing as npt

from coordinator.frontiers import find_frontiers
from gridmap.occupancy import OccupancyMap
from gridmap.planning import GridPlanner, traversable
from protocol.grid import FREE, OCCUPIED, UNKNOWN
from sims.laser import LaserConfig, LaserScanner
from sims.worlds import load_world


def best_ms(action: Callable[[], object], repeat: int = 5) -> float:
    """Best wall time of ``repeat`` calls, in milliseconds."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        action()
        times.append(time.perf_counter() - start)
    return 1e3 * min(times)


def report(name: str, ours_ms: float, baseline_ms: float) -> None:
    """One result line."""
    print(f"{name:<44} {ours_ms:9.2f} ms   baseline {baseline_ms:9.2f} ms   "
          f"x{baseline_ms / ours_ms:7.1f}")  # fmt: skip


def networkx_graph(passable: npt.NDArray[np.bool_], res: float) -> nx.Graph[int]:
    """The planner's graph rebuilt in networkx (8-connected, no corner cutting)."""
    height, width = passable.shape
    graph: nx.Graph[int] = nx.Graph()
    for iy, ix in np.argwhere(passable):
        a = int(iy) * width + int(ix)
        graph.add_node(a)
        for dx, dy in ((1, 0), (0, 1), (1, 1), (-1, 1)):
            jx, jy = int(ix) + dx, int(iy) + dy
            if not (0 <= jx < width and jy < height and passable[jy, jx]):
                continue
            if dx and dy and not (passable[iy, jx] and passable[jy, ix]):
                continue
            graph.add_edge(a, jy * width + jx, weight=res * math.hypot(dx, dy))
    return graph


def bench_planner(truth: OccupancyMap) -> None:
    """Single-source distances on the depot grid."""
    geo = truth.geometry
    passable = traversable(truth.cells, geo, 0.2)
    start_ms = time.perf_counter()
    planner = GridPlanner(passable, geo.resolution_m)
    build_ms = 1e3 * (time.perf_counter() - start_ms)
    cells = np.argwhere(passable)
    iy, ix = (int(v) for v in cells[len(cells) // 2])
    ours = best_ms(lambda: planner.distances_from((ix, iy)))
    graph = networkx_graph(passable, geo.resolution_m)
    base = best_ms(lambda: nx.single_source_dijkstra_path_length(graph, iy * geo.width + ix), 1)
    print(f"grid {geo.width} x {geo.height}, {int(passable.sum())} passable, "
          f"planner build {build_ms:.1f} ms")  # fmt: skip
    report("GridPlanner.distances_from vs networkx", ours, base)


def bench_frontiers(truth: OccupancyMap) -> None:
    """Frontiers of the map with its right half still unknown."""
    cells = truth.cells.copy()
    cells[:, cells.shape[1] // 2 :] = UNKNOWN
    passable = traversable(cells, truth.geometry, 0.2)
    ours = best_ms(lambda: find_frontiers(cells, truth.geometry, passable))

    def scan_cells() -> int:
        count = 0
        height, width = cells.shape
        for iy in range(height):
            for ix in range(width):
                if cells[iy, ix] != FREE:
                    continue
                for jx, jy in ((ix + 1, iy), (ix - 1, iy), (ix, iy + 1), (ix, iy - 1)):
                    if 0 <= jx < width and 0 <= jy < height and cells[jy, jx] == UNKNOWN:
                        count += 1
                        break
        return count

    report("find_frontiers vs per-cell frontier scan", ours, best_ms(scan_cells, 1))


def scalar_scan(truth: OccupancyMap, config: LaserConfig, x_m: float, y_m: float) -> int:
    """One ray at a time, one cell at a time (Amanatides & Woo, 1987, §3)."""
    geo = truth.geometry
    gx, gy = (x_m - geo.origin_x_m) / geo.resolution_m, (y_m - geo.origin_y_m) / geo.resolution_m
    limit = config.range_m / geo.resolution_m
    seen = set()
    for angle in config.ray_offsets_rad():
        dx, dy = math.cos(angle), math.sin(angle)
        ix, iy = math.floor(gx), math.floor(gy)
        step_x, step_y = (1 if dx >= 0 else -1), (1 if dy >= 0 else -1)
        delta_x, delta_y = 1 / max(abs(dx), 1e-12), 1 / max(abs(dy), 1e-12)
        t_x = ((ix + 1 - gx) if dx >= 0 else (gx - ix)) * delta_x
        t_y = ((iy + 1 - gy) if dy >= 0 else (gy - iy)) * delta_y
        while min(t_x, t_y) <= limit:
            if t_x < t_y:
                ix, t_x = ix + step_x, t_x + delta_x
            else:
                iy, t_y = iy + step_y, t_y + delta_y
            if not geo.contains(ix, iy) or truth.cells[iy, ix] != FREE:
                if geo.contains(ix, iy) and truth.cells[iy, ix] == OCCUPIED:
                    seen.add(iy * geo.width + ix)
                break
            seen.add(iy * geo.width + ix)
    return len(seen)


def bench_laser(truth: OccupancyMap) -> None:
    """A 360-ray, 8 m scan from the middle of the map."""
    config = LaserConfig()
    scanner = LaserScanner(config)
    x, y = truth.geometry.cell_to_world(truth.geometry.width // 2, truth.geometry.height // 2)
    ours = best_ms(lambda: scanner.scan(truth, x, y, 0.3), 20)
    base = best_ms(lambda: scalar_scan(truth, config, x, y), 3)
    report("LaserScanner.scan vs per-ray Python walk", ours, base)


def main() -> None:
    """Run every benchmark on the built-in depot world (0.05 m cells)."""
    truth = load_world("nav2_depot")
    bench_planner(truth)
    bench_frontiers(truth)
    bench_laser(truth)


if __name__ == "__main__":
    main()
