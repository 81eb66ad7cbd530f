"""The per-iteration full-grid work around the planner: the agent's path check, the broadcast.

On a warehouse of about ``--cells`` cells (``bench_scale.warehouse``), each part is timed
against the way it was done before, in the same run, alternating old and new ``--repeat``
times (``time.process_time``, medians), and every answer is checked equal:

* ``path check``: the agent's check that its map (the coordinator's broadcasts joined with
  its own cells) does not block the coordinator's path. Old: the join of the two whole grids
  (``np.maximum``), then the disc test as a loop over every cell offset within the robot's
  radius. New: :func:`gridmap.paths.path_blocked_in` joins the path's box only and tests the
  disc by row runs of prefix sums. Paths are the coarse planner's on the warehouse, half of
  them blocked by a cell the agent mapped occupied.
* ``elevated check``: whether the coordinator has an elevated layer to broadcast in a
  UGV-only run. Old: the whole layer compared with UNKNOWN; new:
  :attr:`~gridmap.replica.MapReplica.any_known`.

Run: ``python benchmarks/bench_agent_maps.py [--cells 1700000] [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import itertools
import math
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
from bench_args import at_least

from gridmap.coarse_planner import CoarsePathPlanner
from gridmap.paths import path_blocked_in
from gridmap.replica import MapReplica
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry

RADIUS_M = 0.2


def old_path_blocked(
    cells: npt.NDArray[np.int8],
    geometry: GridGeometry,
    path_xy: Sequence[tuple[float, float]],
    radius_m: float,
) -> bool:
    """The path check as it was before (the baseline), on the whole joined grid."""
    pts = np.asarray(path_xy, dtype=np.float64)
    if len(pts) < 2:
        return False

    def along(p: npt.NDArray[np.float64]) -> npt.NDArray[np.int64] | None:
        res = geometry.resolution_m
        samples = [p[:1]]
        for a, b in itertools.pairwise(p):
            n = max(1, math.ceil(float(np.hypot(*(b - a))) / (0.5 * res)))
            t = np.arange(1, n + 1, dtype=np.float64)[:, None] / n
            samples.append(a + t * (b - a))
        xy = np.concatenate(samples)
        ix = np.floor((xy[:, 0] - geometry.origin_x_m) / res).astype(np.int64)
        iy = np.floor((xy[:, 1] - geometry.origin_y_m) / res).astype(np.int64)
        if bool(((ix < 0) | (ix >= geometry.width) | (iy < 0) | (iy >= geometry.height)).any()):
            return None
        found: npt.NDArray[np.int64] = np.unique(np.stack([ix, iy], axis=1), axis=0)
        return found

    first, rest = along(pts[:2]), along(pts[1:])
    if first is None or rest is None:
        return True
    reach = math.floor(radius_m / geometry.resolution_m)
    cells_along = np.concatenate([first, rest])
    x0, y0 = np.maximum(cells_along.min(axis=0) - reach, 0)
    x1, y1 = cells_along.max(axis=0) + reach + 1
    occupied = cells[y0:y1, x0:x1] == OCCUPIED
    if bool(occupied[first[:, 1] - y0, first[:, 0] - x0].any()):
        return True
    for dy in range(-reach, reach + 1):
        for dx in range(-reach, reach + 1):
            if (dx * dx + dy * dy) * geometry.resolution_m**2 > radius_m**2:
                continue
            ix, iy = rest[:, 0] + dx, rest[:, 1] + dy
            on = (ix >= 0) & (ix < geometry.width) & (iy >= 0) & (iy < geometry.height)
            if bool(occupied[iy[on] - y0, ix[on] - x0].any()):
                return True
    return False


def timed(fn: Callable[[], object], repeat: int) -> float:
    """Median process time of ``fn`` over ``repeat`` calls (s)."""
    times = []
    for _ in range(repeat):
        t = time.process_time()
        fn()
        times.append(time.process_time() - t)
    return statistics.median(times)


def compare(
    name: str,
    old: Callable[[], object],
    new: Callable[[], object],
    args: argparse.Namespace,
    per: int,
) -> None:
    """Alternate old and new, print their medians (ms per item) and the new/old ratio."""
    olds, news = [], []
    for _ in range(args.repeat):
        olds.append(timed(old, 1))
        news.append(timed(new, 1))
    o, n = 1e3 * statistics.median(olds) / per, 1e3 * statistics.median(news) / per
    print(f"{name:<16} {o:>9.3f} {n:>9.3f} {n / o:>9.3f}")


def main() -> None:
    """Build the maps and paths, check the answers agree, time old and new."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    parser.add_argument("--cells", type=at_least(1), default=1_700_000, help="warehouse cells")
    parser.add_argument("--paths", type=at_least(1), default=40, help="paths checked per repeat")
    parser.add_argument("--repeat", type=at_least(1), default=5, help="alternating old/new repeats")
    parser.add_argument(
        "--seed", type=at_least(0), default=0, help="seed of starts, goals, reveals"
    )
    args = parser.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_scale import warehouse

    truth = warehouse(args.cells)
    geo = truth.geometry
    cells = np.asarray(truth.cells)
    rng = np.random.default_rng(args.seed)
    print(f"warehouse {geo.width} x {geo.height} = {geo.size} cells at {geo.resolution_m} m")

    # The coordinator's map: the warehouse; the agent's own: unknown but where a block is put.
    coord = cells.copy()
    own = np.full_like(coord, UNKNOWN)
    planner = CoarsePathPlanner(RADIUS_M)
    free = np.argwhere(cells == FREE)
    paths: list[list[tuple[float, float]]] = []
    while len(paths) < args.paths:
        sy, sx = free[rng.integers(len(free))]
        step = rng.normal(0.0, 60.0, 2).astype(int)  # goals a few metres away
        gx, gy = int(sx + step[0]), int(sy + step[1])
        if not geo.contains(gx, gy) or cells[gy, gx] != FREE:
            continue
        path = planner.plan(
            cells, geo, geo.cell_to_world(int(sx), int(sy)), geo.cell_to_world(gx, gy)
        )
        if path is not None and len(path) > 2:
            paths.append(path)
    for path in paths[::2]:  # block every other path on the agent's own map
        ix, iy = geo.world_to_cell(*path[len(path) // 2])
        own[iy, ix] = OCCUPIED

    def joined_whole() -> npt.NDArray[np.int8]:
        return np.maximum(coord, own)

    def window(rows: slice, cols: slice) -> npt.NDArray[np.int8]:
        return np.maximum(coord[rows, cols], own[rows, cols])

    old_answers = [old_path_blocked(joined_whole(), geo, p, RADIUS_M) for p in paths]
    new_answers = [path_blocked_in(window, geo, p, RADIUS_M) for p in paths]
    if old_answers != new_answers:
        raise SystemExit("the path checks disagree")
    lengths = [float(np.hypot(*np.diff(np.asarray(p), axis=0).T).sum()) for p in paths]
    print(
        f"{len(paths)} paths, {sum(old_answers)} blocked, median {statistics.median(lengths):.1f} m"
    )

    elevated = MapReplica(geo, layer="elevated")
    print(f"{'part':<16} {'old ms':>9} {'new ms':>9} {'new/old':>9}")
    compare(
        "path check",
        lambda: [old_path_blocked(joined_whole(), geo, p, RADIUS_M) for p in paths],
        lambda: [path_blocked_in(window, geo, p, RADIUS_M) for p in paths],
        args,
        len(paths),
    )
    compare(
        "elevated check",
        lambda: bool((elevated.cells != UNKNOWN).any()),
        lambda: elevated.any_known,
        args,
        1,
    )


if __name__ == "__main__":
    main()
