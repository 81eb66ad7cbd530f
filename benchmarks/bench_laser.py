"""LaserScanner.scan (the staged walk) against the walk of every crossing it replaced.

The baseline is ``tests/sims/laser_oracle.py`` (the vectorised walk of every crossing up to
the range, as it was), measured in the same run on the same poses: free cells of a warehouse
of ``--cells`` cells (``bench_scale.warehouse``, 0.03 m, so 268 crossings per axis of an 8 m
ray; default 1.7 M cells) and of every built-in world, with random headings, the default
laser (8 m, 360 rays). Both scanners run in turn on each pose set, ``--repeat`` times; the
table holds the median milliseconds per scan (CPU time of this process: user and kernel,
so page faults of large temporaries count) and their ratio. Every scan's cells are compared,
and a mismatch stops the benchmark.

Run: ``python benchmarks/bench_laser.py [--cells N] [--poses N] [--repeat N]``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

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
        got, want = ours.scan(truth, *pose), full.scan(truth, *pose)
        if not (np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])):
            raise SystemExit(f"{name}: cells differ from the full walk at pose {pose}")
    times: dict[str, list[float]] = {"staged": [], "full": []}
    for _ in range(repeat):
        times["full"].append(time_scans(full.scan, truth, poses))
        times["staged"].append(time_scans(ours.scan, truth, poses))
    staged, base = statistics.median(times["staged"]), statistics.median(times["full"])
    print(f"{name:<34} {len(poses):>6} {staged:>10.3f} {base:>10.3f} {base / staged:>7.2f}")


def main() -> None:
    """Parse the flags and print the table."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    parser.add_argument("--cells", type=int, default=1_700_000, help="warehouse size in cells")
    parser.add_argument("--poses", type=int, default=300, help="poses per map")
    parser.add_argument("--repeat", type=int, default=5, help="interleaved repeats")
    parser.add_argument("--seed", type=int, default=0, help="seed of the poses")
    args = parser.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_scale import warehouse

    print(f"{'map':<34} {'poses':>6} {'staged ms':>10} {'full ms':>10} {'x full':>7}")
    truth = warehouse(args.cells)
    geo = truth.geometry
    name = f"warehouse {geo.width}x{geo.height}"
    compare(name, truth, free_poses(truth, args.poses, args.seed), args.repeat)
    for world in world_names():
        truth = load_world(world)
        compare(world, truth, free_poses(truth, args.poses, args.seed), args.repeat)


if __name__ == "__main__":
    main()
