"""Recording's cost: a 20-UGV in-process exploration with and without the bus recorded.

Issue 14's budget: recording adds at most 10 % to the run's wall time. Both variants run
the same seeded scenario (sync iterations make them the same work), interleaved
(plain, recorded, plain, recorded, ...); the ratio of the medians is printed with the file
size and message count, measured in the same run.

    python benchmarks/bench_record.py [--world aws_small_house] [--ugv 20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from cli.record import explore_recorded
from recording import read_recording
from sims.explore import explore
from sims.scenario import ExploreScenario

BUDGET = 1.10


def main(argv: list[str] | None = None) -> int:
    """Run the comparison; exit 1 if the ratio is over budget."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--world", default="aws_small_house")
    parser.add_argument("--ugv", type=int, default=20)
    parser.add_argument("--iterations", type=int, default=20, help="max iterations per run")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    scenario = ExploreScenario(
        world=args.world, ugvs=args.ugv, max_iterations=args.iterations, fleet="bench"
    )
    plain: list[float] = []
    recorded: list[float] = []
    with tempfile.TemporaryDirectory(prefix="bench-record-") as tmp:
        for i in range(args.repeat):
            t0 = time.perf_counter()
            base = explore(scenario)
            plain.append(time.perf_counter() - t0)
            path = Path(tmp) / f"run{i}.mcap"
            t0 = time.perf_counter()
            run = explore_recorded(scenario, record=path, live=False)
            recorded.append(time.perf_counter() - t0)
            if run.result.iterations != base.result.iterations:
                print("warning: the two runs differ in iterations", file=sys.stderr)
            size_mb = path.stat().st_size / 1e6
            messages = len(read_recording(path).messages)
            print(
                f"repeat {i}: plain {plain[-1]:.2f} s, recorded {recorded[-1]:.2f} s "
                f"({run.result.iterations} iterations, {messages} bus messages, {size_mb:.1f} MB)"
            )
    ratio = statistics.median(recorded) / statistics.median(plain)
    print(
        f"{args.world}, {args.ugv} UGVs: median wall plain {statistics.median(plain):.2f} s, "
        f"recorded {statistics.median(recorded):.2f} s, ratio {ratio:.3f} (budget {BUDGET})"
    )
    return 0 if ratio <= BUDGET else 1


if __name__ == "__main__":
    sys.exit(main())
