"""Recording's cost: a 20-UGV in-process exploration with and without the bus recorded.

Issue 14's budget: recording adds at most 10 % to the run's wall time. Both variants run
the same seeded scenario (sync iterations make them the same work). On a shared machine a
whole run's wall time drifts with what else runs, so the comparison is built to cancel that:

* one discarded warm-up run of each variant (imports, caches, the first router);
* ``--repeat`` pairs, each a plain and a recorded run back to back, in ABBA order (plain
  first in even pairs, recorded first in odd ones), so neither variant always runs second;
* the ratio of each pair (recorded / plain) is taken on its own, and the headline is the
  median of the pair ratios, with their min and max (the spread) and the ratio of the
  medians beside it; the same for the process's CPU time (every thread of this process:
  what recording itself costs, whatever the other load);
* the load average before and after, so a run on a busy machine says so.

    python benchmarks/bench_record.py [--world aws_small_house] [--ugv 20] [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from bench_args import at_least

from cli.record import explore_recorded
from recording import read_recording
from sims.explore import ExploreRun, explore
from sims.scenario import ExploreScenario

BUDGET = 1.10


@dataclass(frozen=True, slots=True)
class Timing:
    """One run: wall and CPU seconds, iterations."""

    wall_s: float
    cpu_s: float
    iterations: int


def _timed(work: Callable[[], ExploreRun]) -> Timing:
    w0, c0 = time.perf_counter(), time.process_time()
    run = work()
    return Timing(time.perf_counter() - w0, time.process_time() - c0, run.result.iterations)


def _spread(ratios: list[float]) -> str:
    return (
        f"median {statistics.median(ratios):.3f} "
        f"(min {min(ratios):.3f}, max {max(ratios):.3f}, n={len(ratios)})"
    )


def main(argv: list[str] | None = None) -> int:
    """Run the comparison; exit 1 if the median pair ratio of wall time is over budget."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--world", default="aws_small_house")
    parser.add_argument("--ugv", type=at_least(1), default=20)
    parser.add_argument("--iterations", type=at_least(1), default=20, help="max iterations per run")
    parser.add_argument("--repeat", type=at_least(1), default=5, help="plain/recorded pairs")
    args = parser.parse_args(argv)
    scenario = ExploreScenario(
        world=args.world, ugvs=args.ugv, max_iterations=args.iterations, fleet="bench"
    )
    load_before = os.getloadavg()[0]
    pairs: list[tuple[Timing, Timing]] = []
    with tempfile.TemporaryDirectory(prefix="bench-record-") as tmp:
        count = 0

        def plain() -> Timing:
            return _timed(lambda: explore(scenario))

        def recorded() -> Timing:
            nonlocal count
            count += 1
            path = Path(tmp) / f"run{count}.mcap"
            timing = _timed(lambda: explore_recorded(scenario, record=path, live=False))
            messages = len(read_recording(path).messages)
            size_mb = path.stat().st_size / 1e6
            print(f"  recorded: {messages} bus messages, {size_mb:.1f} MB", flush=True)
            path.unlink()
            return timing

        plain()
        recorded()  # warm-up, discarded
        for i in range(args.repeat):
            if i % 2 == 0:
                a = plain()
                b = recorded()
            else:
                b = recorded()
                a = plain()
            pairs.append((a, b))
            if a.iterations != b.iterations:
                print("warning: the pair differs in iterations", file=sys.stderr)
            print(
                f"pair {i} ({'plain first' if i % 2 == 0 else 'recorded first'}): wall "
                f"{a.wall_s:.2f} -> {b.wall_s:.2f} s ({b.wall_s / a.wall_s:.3f}), cpu "
                f"{a.cpu_s:.2f} -> {b.cpu_s:.2f} s ({b.cpu_s / a.cpu_s:.3f}), "
                f"{a.iterations} iterations",
                flush=True,
            )
    load_after = os.getloadavg()[0]
    wall = [b.wall_s / a.wall_s for a, b in pairs]
    cpu = [b.cpu_s / a.cpu_s for a, b in pairs]
    medians = statistics.median(b.wall_s for _, b in pairs) / statistics.median(
        a.wall_s for a, _ in pairs
    )
    print(
        f"{args.world}, {args.ugv} UGVs, {os.cpu_count()} cores, load {load_before:.2f} -> "
        f"{load_after:.2f}"
    )
    print(f"wall ratio (recorded/plain) per pair: {_spread(wall)}; ratio of medians {medians:.3f}")
    print(f"cpu ratio (recorded/plain) per pair:  {_spread(cpu)}")
    print(f"budget: wall ratio <= {BUDGET}")
    return 0 if statistics.median(wall) <= BUDGET else 1


if __name__ == "__main__":
    sys.exit(main())
