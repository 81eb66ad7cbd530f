"""LaserScanner.scan (the compiled walk) against the vectorised numpy walk it replaced.

The baseline is ``tests/sims/laser_oracle.py`` (the walk of every crossing, as the last
release scanned; also the tests' oracle), measured in the same run on the same poses: free
cells of a warehouse of ``--cells`` cells (``bench_scale.warehouse``, 0.03 m, so 268
crossings per axis of an 8 m ray; default 1.7 M cells) and of every built-in world, with
random headings, the default laser (8 m, 360 rays). Both scanners run in turn on each pose
set, ``--repeat`` times; the table holds the median milliseconds per scan (CPU time of this
process: user and kernel) and their ratio. The compiled walk's cells are compared with the
baseline's on every pose, and a mismatch stops the benchmark. The first call's compile is
not timed.

Last, the warehouse poses are scanned through one scanner by one thread and then split
between two threads: the compiled walk releases the GIL, so on two idle cores the two
threads take about half the wall time of one.

Run: ``python benchmarks/bench_laser.py [--cells N] [--poses N] [--repeat N]``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import threading
import time
from pathlib import Path

import numpy as np
from bench_args import at_least

from gridmap.occupancy import OccupancyMap
from protocol.grid import FREE
from sims.laser import LaserConfig, LaserScanner
from sims.worlds import load_world, world_names

ROOT = Path(__file__).resolve().parents[1]
Pose = tuple[float, float, float]


def free_poses(truth: OccupancyMap, count: int, seed: int) -> list[Pose]:
    """``count`` poses at the centres of random free cells, random headings."""
    free = np.argwhere(truth.cells == FREE)
    rng = np.random.default_rng(seed)
    poses = []
    for iy, ix in free[rng.choice(len(free), size=min(count, len(free)), replace=False)]:
        x, y = truth.geometry.cell_to_world(int(ix), int(iy))
        poses.append((x, y, float(rng.uniform(-math.pi, math.pi))))
    return poses


def time_scans(scan: object, truth: OccupancyMap, poses: list[Pose]) -> float:
    """Milliseconds of CPU time per scan over ``poses``."""
    start = time.process_time()
    for pose in poses:
        scan(truth, *pose)  # type: ignore[operator]
    return 1e3 * (time.process_time() - start) / len(poses)


def compare(name: str, truth: OccupancyMap, poses: list[Pose], repeat: int) -> None:
    """One table row: both scanners on the same poses, interleaved; outputs checked."""
    sys.path.insert(0, str(ROOT))
    from tests.sims.laser_oracle import ReferenceScanner

    ours, full = LaserScanner(LaserConfig()), ReferenceScanner(LaserConfig())
    for pose in poses:
        want, got = full.scan(truth, *pose), ours.scan(truth, *pose)
        if not (np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])):
            raise SystemExit(f"{name}: the compiled walk's cells differ at pose {pose}")
    times: dict[str, list[float]] = {"compiled": [], "full": []}
    for _ in range(repeat):
        times["full"].append(time_scans(full.scan, truth, poses))
        times["compiled"].append(time_scans(ours.scan, truth, poses))
    new, base = statistics.median(times["compiled"]), statistics.median(times["full"])
    print(f"{name:<34} {len(poses):>6} {new:>11.3f} {base:>10.3f} {base / new:>9.2f}")


def wall_time(scan: object, truth: OccupancyMap, poses: list[Pose], threads: int) -> float:
    """Seconds of wall time for ``threads`` threads to scan ``poses`` between them."""

    def run(part: list[Pose]) -> None:
        for pose in part:
            scan(truth, *pose)  # type: ignore[operator]

    workers = [threading.Thread(target=run, args=(poses[i::threads],)) for i in range(threads)]
    start = time.perf_counter()
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join()
    return time.perf_counter() - start


def threads(truth: OccupancyMap, poses: list[Pose], repeat: int) -> None:
    """Wall time of one thread and of two threads scanning the same poses."""
    sys.path.insert(0, str(ROOT))
    from tests.sims.laser_oracle import ReferenceScanner

    print(f"\n{'walk':<10} {'1 thread s':>11} {'2 threads s':>12} {'ratio':>6}")
    for name, scanner in (
        ("compiled", LaserScanner(LaserConfig())),
        ("full", ReferenceScanner(LaserConfig())),
    ):
        one = statistics.median(wall_time(scanner.scan, truth, poses, 1) for _ in range(repeat))
        two = statistics.median(wall_time(scanner.scan, truth, poses, 2) for _ in range(repeat))
        print(f"{name:<10} {one:>11.3f} {two:>12.3f} {two / one:>6.2f}")


def main() -> None:
    """Parse the flags and print the table."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    parser.add_argument(
        "--cells", type=at_least(1), default=1_700_000, help="warehouse size in cells"
    )
    parser.add_argument("--poses", type=at_least(1), default=300, help="poses per map")
    parser.add_argument("--repeat", type=at_least(1), default=5, help="interleaved repeats")
    parser.add_argument("--seed", type=at_least(0), default=0, help="seed of the poses")
    args = parser.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_scale import warehouse

    print(f"{'map':<34} {'poses':>6} {'compiled ms':>11} {'full ms':>10} {'x full':>9}")
    house = warehouse(args.cells)
    name = f"warehouse {house.geometry.width}x{house.geometry.height}"
    house_poses = free_poses(house, args.poses, args.seed)
    compare(name, house, house_poses, args.repeat)
    for world in world_names():
        truth = load_world(world)
        compare(world, truth, free_poses(truth, args.poses, args.seed), args.repeat)
    threads(house, house_poses, args.repeat)


if __name__ == "__main__":
    main()
