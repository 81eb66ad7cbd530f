"""How a coordinator iteration grows with the map and the fleet: a table and a PNG.

The maps are warehouses tiled from the Nav2 depot map (``tests/data/maps/nav2_depot``:
ros-navigation/navigation2, nav2_bringup/maps/depot.pgm, Apache-2.0; 30 m x 15 m at 0.05 m),
resampled to 0.03 m (the resolution of the Nav2 warehouse map issue 9 was measured on):
tiles side by side with three 2 m doors through every shared wall, cropped to the wanted
number of cells and closed by an outer wall (:func:`warehouse`).

Each configuration (map cells x robots) runs a bus-free exploration in this process: the
robots drive the coarse planner's paths for up to 5 m, scan with the simulated laser every
metre (a goal reached is blacklisted, as the coordinator does), each robot's cells go
through a :class:`~gridmap.replica.MapWriter` delta into the coordinator's
:class:`~gridmap.replica.MapReplica` (fusion), and the coordinator plans on the fused map.
The parts of an iteration are timed: ``fusion`` (fusing the deltas and the broadcast
delta), ``grids`` (traversability and block graph), ``frontiers``, ``costing`` (distance
fields and costs) and ``allocation``. The exact planner, on the same maps, is the baseline
of the ratio column (timed on every ``--exact-every``-th iteration, where it fits).

Each configuration runs ``--repeat`` times (the runs are deterministic, only the timings
vary); the table holds the medians. Run: ``python benchmarks/bench_scale.py [--out DIR]``;
writes ``scale.csv`` and ``scale.png``.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from bench_args import at_least

from coordinator.allocation import NearestAllocator
from coordinator.exploration import ExplorationConfig, make_planner
from coordinator.iteration_plan import RobotState
from gridmap.occupancy import OccupancyMap
from gridmap.replica import MapReplica, MapWriter
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from sims.laser import LaserConfig, LaserScanner
from sims.worlds import load_world

PARTS = ("fusion", "grids", "frontiers", "costing", "allocation")
HORIZON_M = 5.0
SCAN_EVERY_M = 1.0


def warehouse(cells: int, resolution_m: float = 0.03) -> OccupancyMap:
    """A warehouse of about ``cells`` cells (2:1) at ``resolution_m``, tiled from the Nav2
    depot (resampled from its 0.05 m, nearest cell) with three 2 m doors in shared walls.

    At 0.03 m, 1.7 M cells are about 55 m x 28 m, the size of the public Nav2 warehouse map
    that issue 9 was measured on (1006 x 1674 cells at 0.03 m).
    """
    depot = load_world("nav2_depot")
    src = np.asarray(depot.cells)
    scale = depot.geometry.resolution_m / resolution_m
    tile_h, tile_w = round(src.shape[0] * scale), round(src.shape[1] * scale)
    rows = np.minimum((np.arange(tile_h) / scale).astype(int), src.shape[0] - 1)
    cols = np.minimum((np.arange(tile_w) / scale).astype(int), src.shape[1] - 1)
    tile = src[rows][:, cols]
    height = max(40, round(math.sqrt(cells / 2)))
    width = max(40, round(cells / height))
    grid = np.tile(tile, (-(-height // tile_h), -(-width // tile_w)))
    door, wall = round(1.0 / resolution_m), round(0.4 / resolution_m)  # half sizes
    for x in range(tile_w, grid.shape[1], tile_w):  # doors through the walls between tiles
        for y0 in range(0, grid.shape[0], tile_h):
            for f in (0.25, 0.5, 0.75):
                y = y0 + int(f * tile_h)
                grid[y - door : y + door, x - wall : x + wall] = FREE
    for y in range(tile_h, grid.shape[0], tile_h):
        for x0 in range(0, grid.shape[1], tile_w):
            for f in (0.25, 0.5, 0.75):
                x = x0 + int(f * tile_w)
                grid[y - wall : y + wall, x - door : x + door] = FREE
    grid = grid[:height, :width].copy()
    grid[[0, 1, -2, -1], :] = OCCUPIED
    grid[:, [0, 1, -2, -1]] = OCCUPIED
    geometry = GridGeometry(width=width, height=height, resolution_m=resolution_m)
    return OccupancyMap(geometry=geometry, cells=grid.astype(np.int8))


def starts_for(truth: OccupancyMap, count: int, seed: int) -> list[tuple[float, float]]:
    """``count`` start points 0.6 m apart on open floor near a random cell."""
    from sims.starts import choose_starts

    return choose_starts(truth, count, radius_m=0.2, rng=np.random.default_rng(seed))


@dataclass(slots=True)
class Timing:
    """Per-iteration seconds of each part."""

    parts: dict[str, list[float]]
    exact: list[float]
    coarse_total: list[float]
    iterations: int
    coverage: float


def explore_bus_free(
    truth: OccupancyMap,
    robots: int,
    *,
    iterations: int,
    exact_every: int,
    seed: int = 0,
) -> Timing:
    """Run ``iterations`` of a bus-free exploration and time the coordinator's parts."""
    geometry = truth.geometry
    scanner = LaserScanner(LaserConfig())
    coarse = make_planner(geometry, ExplorationConfig(planner="coarse"))
    allocator = NearestAllocator()
    poses = starts_for(truth, robots, seed)
    ids = [f"ugv{i + 1}" for i in range(robots)]
    own = {a: np.full(geometry.size, UNKNOWN, dtype=np.int8) for a in ids}
    writers = {a: MapWriter(a, 1, geometry) for a in ids}
    fusion = MapReplica(geometry)
    broadcast = MapWriter("coordinator", 1, geometry)
    timing = Timing(parts={p: [] for p in PARTS}, exact=[], coarse_total=[], iterations=0,
                    coverage=0.0)  # fmt: skip
    sensed = [[p] for p in poses]
    # As the coordinator does: a goal reached that is still a frontier is not chosen again.
    blacklist: list[tuple[float, float]] = []
    for it in range(iterations):
        for agent, points in zip(ids, sensed, strict=True):
            for x, y in points:
                index, values = scanner.scan(truth, x, y, 0.0)
                own[agent][index] = np.maximum(own[agent][index], values)
        t1 = time.perf_counter()
        for agent in ids:
            fusion.offer(writers[agent].delta(own[agent]))
        broadcast.delta(fusion.cells)
        cells = broadcast.cells.reshape(geometry.height, geometry.width)
        t_fusion = time.perf_counter() - t1
        states = [
            RobotState(agent_id=a, kind="ugv", x_m=x, y_m=y)
            for a, (x, y) in zip(ids, poses, strict=True)
        ]
        plan = coarse.plan(cells, states, allocator=allocator, blacklist_xy=blacklist)
        timing.parts["fusion"].append(t_fusion)
        for part in PARTS[1:]:
            timing.parts[part].append(plan.timings_s[part])
        timing.coarse_total.append(t_fusion + sum(plan.timings_s.values()))
        if exact_every and it % exact_every == 0:
            exact = make_planner(geometry, ExplorationConfig())
            e0 = time.perf_counter()
            exact.plan(cells, states, allocator=allocator)
            timing.exact.append(t_fusion + time.perf_counter() - e0)
        timing.iterations = it + 1
        if not plan.any_reachable:
            break
        sensed = []
        for row, agent in enumerate(ids):
            path = plan.path_for(agent)
            if path is None:
                sensed.append([])
                continue
            points, travelled, next_scan = [], 0.0, SCAN_EVERY_M
            x, y = poses[row]
            for a, b in itertools.pairwise(path):
                step = geometry.resolution_m * math.dist(a, b)
                if travelled + step > HORIZON_M:
                    break
                travelled += step
                x, y = geometry.cell_to_world(*b)
                if travelled >= next_scan:
                    points.append((x, y))
                    next_scan += SCAN_EVERY_M
            points.append((x, y))
            poses[row] = (x, y)
            sensed.append(points)
            goal = plan.goal_for(agent)
            if goal is not None and geometry.world_to_cell(x, y) == goal.cell:
                blacklist.append(goal.xy_m)
    known = (fusion.cells == FREE).reshape(geometry.height, geometry.width)
    floor = np.asarray(truth.cells) == FREE
    timing.coverage = float((known & floor).sum() / max(1, floor.sum()))
    return timing


def _median_ms(values: list[float]) -> float:
    return 1e3 * statistics.median(values) if values else math.nan


def main() -> None:
    """Print the scaling table and write CSV + PNG."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cells", default="100000,250000,500000,1000000,1700000,2500000,4000000")
    parser.add_argument("--robots", default="1,2,3,4,8,16")
    parser.add_argument("--iterations", type=at_least(1), default=25)
    parser.add_argument("--exact-every", type=at_least(0), default=5)
    parser.add_argument("--exact-max-cells", type=at_least(0), default=2_000_000)
    parser.add_argument(
        "--repeat", type=at_least(1), default=3, help="runs per configuration (median)"
    )
    parser.add_argument("--out", type=Path, default=Path("out/bench_scale"))
    args = parser.parse_args()
    sizes = [int(v) for v in args.cells.split(",")]
    fleets = [int(v) for v in args.robots.split(",")]
    args.out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, float]] = []
    header = (f"{'cells':>9} {'robots':>6} {'iter':>5} " + " ".join(f"{p:>10}" for p in PARTS)
              + f" {'total ms':>9} {'exact ms':>9} {'ratio':>6}")  # fmt: skip
    print(header)
    for size in sizes:
        truth = warehouse(size)
        for robots in fleets:
            exact_every = args.exact_every if truth.geometry.size <= args.exact_max_cells else 0
            runs = [
                explore_bus_free(truth, robots, iterations=args.iterations, exact_every=exact_every)
                for _ in range(args.repeat)
            ]
            t = runs[0]
            row = {"cells": float(truth.geometry.size), "robots": float(robots),
                   "iterations": float(t.iterations)}  # fmt: skip
            for part in PARTS:
                row[part + "_ms"] = statistics.median(_median_ms(r.parts[part]) for r in runs)
            row["total_ms"] = statistics.median(_median_ms(r.coarse_total) for r in runs)
            row["exact_ms"] = statistics.median(_median_ms(r.exact) for r in runs)
            rows.append(row)
            print(f"{truth.geometry.size:>9} {robots:>6} {t.iterations:>5} "
                  + " ".join(f"{row[p + '_ms']:>10.1f}" for p in PARTS)
                  + f" {row['total_ms']:>9.1f} {row['exact_ms']:>9.1f}"
                  f" {row['exact_ms'] / row['total_ms']:>6.1f}", flush=True)  # fmt: skip
    with (args.out / "scale.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    plot(rows, sizes, fleets, args.out / "scale.png")
    print(f"wrote {args.out / 'scale.csv'} and {args.out / 'scale.png'}")


def plot(rows: list[dict[str, float]], sizes: list[int], fleets: list[int], path: Path) -> None:
    """Two panels: parts against map cells (3 robots or nearest), total against robots."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.5))
    middle = min(fleets, key=lambda f: abs(f - 3))
    chosen = [r for r in rows if r["robots"] == middle]
    cells = [r["cells"] / 1e6 for r in chosen]
    for part in PARTS:
        left.plot(cells, [r[part + "_ms"] for r in chosen], marker="o", label=part)
    left.plot(cells, [r["total_ms"] for r in chosen], marker="s", color="k", label="total")
    exact = [(c, r["exact_ms"]) for c, r in zip(cells, chosen, strict=True)
             if math.isfinite(r["exact_ms"])]  # fmt: skip
    if exact:
        left.plot(*zip(*exact, strict=True), marker="x", color="k", linestyle="--",
                  label="exact planner (total)")  # fmt: skip
    left.set_yscale("log")
    left.set_xlabel("map cells [millions]")
    left.set_ylabel("median time per iteration [ms]")
    left.set_title(f"coarse planner, {middle} robots")
    left.legend()
    for size in sizes:
        series = [r for r in rows if abs(r["cells"] - size) / size < 0.05]
        right.plot([r["robots"] for r in series], [r["total_ms"] for r in series], marker="o",
                   label=f"{size / 1e6:.1f} M cells")  # fmt: skip
    right.set_xlabel("robots")
    right.set_ylabel("median iteration (coordinator) [ms]")
    right.set_title("coarse planner: total against fleet size")
    right.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
