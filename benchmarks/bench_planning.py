"""Timings of the grid hot paths, each against a simple baseline measured in the same run.

* GridPlanner.distances_from (scipy csgraph Dijkstra) vs networkx Dijkstra on the same graph;
* find_frontiers on a half-explored map vs a per-cell Python scan for frontier cells;
* LaserScanner.scan (vectorised grid walk) vs one ray at a time in Python;
* the coarse planner's parts against the exact planner's on a warehouse of ``--cells`` cells
  (``bench_scale.warehouse``, default 1.7 M): inflation (disc rectangles vs the distance
  transform), the grids' update after a local change vs a rebuild, frontiers (tracker vs
  ``find_frontiers``), and one distance field from a robot: scipy.sparse.csgraph on the block
  graph (the one used), scikit-image's ``graph.MCP_Geometric`` and scikit-fmm on the block
  grid (when installed), against the exact fine-grid Dijkstra.

With ``--replay N``: the coordinator's whole planning step on the fused maps and robots of
the first N iterations of a recorded 3-UGV warehouse exploration (``planning_replay``;
``--recording FILE`` keeps the recording between runs), today's planner against the
baseline of ``planning_replay.baseline_planner``, interleaved: CPU time per plan (median)
and whether every plan is identical (frontiers, goals, costs, routes).

Run: ``python benchmarks/bench_planning.py [--cells N] [--replay N]``. Prints milliseconds
(median of interleaved repeats; the machine may be shared) and the speed-up over each
baseline.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np
import numpy.typing as npt
from bench_args import at_least
from scipy.sparse.csgraph import dijkstra

from coordinator.frontier_tracker import FrontierTracker
from coordinator.frontiers import find_frontiers
from gridmap.coarse_planner import CoarsePlanner
from gridmap.occupancy import OccupancyMap
from gridmap.planning import GridPlanner, traversable
from gridmap.traversability import inflate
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


def median_ms(actions: dict[str, Callable[[], object]], repeat: int = 5) -> dict[str, float]:
    """Median wall time (ms) of each action over ``repeat`` interleaved rounds."""
    times: dict[str, list[float]] = {name: [] for name in actions}
    for _ in range(repeat):
        for name, action in actions.items():
            start = time.perf_counter()
            action()
            times[name].append(time.perf_counter() - start)
    return {name: 1e3 * statistics.median(values) for name, values in times.items()}


def median_cpu_ms(actions: dict[str, Callable[[], object]], repeat: int) -> dict[str, float]:
    """Median CPU time (ms, ``time.process_time``) of each action, interleaved."""
    times: dict[str, list[float]] = {name: [] for name in actions}
    for _ in range(repeat):
        for name, action in actions.items():
            start = time.process_time()
            action()
            times[name].append(time.process_time() - start)
    return {name: 1e3 * statistics.median(values) for name, values in times.items()}


def half_explored(truth: OccupancyMap) -> npt.NDArray[np.int8]:
    """The map with its right half unknown."""
    cells = truth.cells.copy()
    cells[:, cells.shape[1] // 2 :] = UNKNOWN
    return cells


def bench_coarse(truth: OccupancyMap, repeat: int) -> None:
    """The coarse planner's parts against the exact planner's on one map."""
    geo = truth.geometry
    cells = half_explored(truth)
    print(f"warehouse {geo.width} x {geo.height} = {geo.size} cells, half explored")
    t = median_ms({
        "edt": lambda: traversable(cells, geo, 0.2),
        "disc": lambda: inflate(cells, geo.resolution_m, 0.2),
    }, repeat)  # fmt: skip
    report("inflate (disc rectangles) vs traversable (EDT)", t["disc"], t["edt"])
    planner = CoarsePlanner(geo, 0.2)
    planner.update(cells)
    passable = traversable(cells, geo, 0.2)
    rng = np.random.default_rng(0)
    free = np.argwhere(passable)
    iy, ix = (int(v) for v in free[len(free) // 3])
    changed = [cells.copy() for _ in range(repeat + 1)]
    unknown = np.argwhere(cells == UNKNOWN)
    for i, version in enumerate(changed):  # an 8 m scan's worth of new cells per version
        y, x = (int(v) for v in unknown[rng.integers(len(unknown))])
        version[max(y - 160, 0) : y + 160, max(x - 160, 0) : x + 160] = truth.cells[
            max(y - 160, 0) : y + 160, max(x - 160, 0) : x + 160
        ]
        if i:
            np.maximum(version, changed[i - 1], out=version)
    versions = iter(changed)
    t = median_ms({
        "rebuild": lambda: GridPlanner(traversable(cells, geo, 0.2), geo.resolution_m),
        "update": lambda: planner.update(next(versions)),
    }, repeat)  # fmt: skip
    report("coarse grids update (8 m patch) vs fine rebuild", t["update"], t["rebuild"])
    tracker = FrontierTracker(geo)
    tracker.update(cells, passable, [(slice(0, geo.height), slice(0, geo.width))])
    window = [(slice(iy - 160, iy + 160), slice(ix - 160, ix + 160))]
    t = median_ms({
        "full": lambda: find_frontiers(cells, geo, passable),
        "tracked": lambda: tracker.update(cells, passable, window),
    }, repeat)  # fmt: skip
    report("FrontierTracker (one window) vs find_frontiers", t["tracked"], t["full"])
    planner.update(cells)
    fine = GridPlanner(passable, geo.resolution_m)
    coarse = planner.coarse
    blocks = np.zeros((coarse.by_count, coarse.bx_count), dtype=bool)
    first = coarse.node_block[coarse.node_part == 1]
    blocks.flat[first] = True  # blocks with a passable part (MCP and FMM need a grid)
    start_block = (iy // coarse.k, ix // coarse.k)
    actions: dict[str, Callable[[], object]] = {
        "exact": lambda: fine.distances_from((ix, iy)),
        "csgraph": lambda: planner.distances([(ix, iy)]),
        "csgraph raw": lambda: dijkstra(coarse.graph, indices=int(coarse.node_of(ix, iy))),
    }
    try:
        from skimage.graph import MCP_Geometric  # type: ignore[import-not-found, unused-ignore]

        costs = np.where(blocks, 1.0, np.inf)
        actions["mcp"] = lambda: MCP_Geometric(costs).find_costs([start_block])
    except ImportError:
        print("(scikit-image not installed: MCP skipped)")
    try:
        import skfmm  # type: ignore[import-untyped, import-not-found, unused-ignore]

        phi = np.ones(blocks.shape)
        phi[start_block] = -1
        mask = ~blocks
        actions["fmm"] = lambda: skfmm.distance(np.ma.MaskedArray(phi, mask), dx=coarse.cell_m)
    except ImportError:
        print("(scikit-fmm not installed: FMM skipped)")
    t = median_ms(actions, repeat)
    for name in ("csgraph", "csgraph raw", "mcp", "fmm"):
        if name in t:
            report(f"distance field: {name} (blocks) vs exact fine", t[name], t["exact"])


def _recorder(times: list[float]) -> Callable[[int, object, float], None]:
    """An ``on_plan`` callback that appends each plan's CPU time to ``times``."""
    return lambda _i, _plan, cpu: times.append(cpu)


def bench_replay(args: argparse.Namespace) -> None:
    """The planning step replayed on a recorded warehouse run: today's vs the baseline."""
    import tempfile

    from bench_scale import warehouse
    from planning_replay import EveryIdFields, baseline_planner, load, record, replay, save

    from coordinator.coarse_iteration import CoarseIterationPlanner
    from gridmap.distance import DistanceFields
    from gridmap.map_server import save_map
    from sims.scenario import ExploreScenario

    path = Path(args.recording) if args.recording else None
    if path is not None and path.exists():
        recording = load(path)
    else:
        with tempfile.TemporaryDirectory(prefix="tandem-bench-") as tmp:
            yaml_path, _ = save_map(warehouse(args.cells), Path(tmp) / "warehouse")
            recording = record(ExploreScenario(
                world=str(yaml_path), ugvs=args.ugv, seed=0, max_iterations=args.replay
            ))  # fmt: skip
        if path is not None:
            save(recording, path)
    calls = min(args.replay, len(recording.calls))
    last: list[CoarseIterationPlanner] = []

    def today(geometry: Any, config: Any) -> CoarseIterationPlanner:
        last[:] = [CoarseIterationPlanner(geometry, config)]
        return last[0]

    planners = {"today": today, "baseline": baseline_planner}
    times: dict[str, list[list[float]]] = {name: [] for name in planners}
    prints = {}
    for _ in range(args.repeat):
        for name, make in planners.items():
            run: list[float] = []
            prints[name] = replay(recording, make, calls=calls, on_plan=_recorder(run))
            times[name].append(run)
    # Per plan, the median over the repeats; then the median plan and the sum.
    per_plan = {name: np.median(np.array(t), axis=0) for name, t in times.items()}
    print(f"planning replay: {calls} plans of a {args.ugv}-UGV warehouse run "
          f"({recording.geometry.size} cells), {args.repeat} interleaved repeats, "
          "CPU time")  # fmt: skip
    new, old = per_plan["today"], per_plan["baseline"]
    report("plan, median (today vs baseline)", 1e3 * float(np.median(new)),
           1e3 * float(np.median(old)))  # fmt: skip
    report("plans, total (today vs baseline)", 1e3 * float(new.sum()), 1e3 * float(old.sum()))
    print(f"new/old CPU ratio: median plan {np.median(new) / np.median(old):.3f}, "
          f"total {new.sum() / old.sum():.3f}; identical plans: "
          f"{prints['today'] == prints['baseline']}")  # fmt: skip
    # The distance fields alone, on the block graph of the last plan replayed.
    grids = last[0].grids
    starts = [grids.start_cell(r.x_m, r.y_m) for r in recording.calls[calls - 1].robots]
    t = median_cpu_ms({
        "compact": lambda: DistanceFields(grids.coarse, starts),
        "every id": lambda: EveryIdFields(grids.coarse, starts),
    }, 5 * args.repeat)  # fmt: skip
    report(f"distance fields, {len(starts)} robots (compact vs every id)",
           t["compact"], t["every id"])  # fmt: skip


def main() -> None:
    """Run every benchmark on the built-in depot world (0.05 m cells), then a warehouse."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cells", type=at_least(1), default=1_700_000, help="warehouse cells")
    parser.add_argument("--repeat", type=at_least(1), default=5, help="interleaved repeats")
    parser.add_argument("--replay", type=at_least(0), default=0,
                        help="only the planning replay of this many iterations")  # fmt: skip
    parser.add_argument("--ugv", type=at_least(1), default=3, help="UGVs of the recorded run")
    parser.add_argument("--recording", default="", help="recording file (kept between runs)")
    args = parser.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    if args.replay:
        bench_replay(args)
        return
    truth = load_world("nav2_depot")
    bench_planner(truth)
    bench_frontiers(truth)
    bench_laser(truth)
    from bench_scale import warehouse

    bench_coarse(warehouse(args.cells), args.repeat)


if __name__ == "__main__":
    main()
