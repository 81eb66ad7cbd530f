"""Issue 10's performance checks for UGV+MAV exploration (Dewan et al. 2013 §VI-B).

Run: python benchmarks/bench_allocation.py [--worlds A,B,C] [--ugv 2..6] [--mav 2]
[--runs 10] [--jobs N] [--out DIR] [--skip-quality] [--skip-timing]. Prints:

1. **Timing** (run alone first, so parallel runs do not disturb it):
   * the IP per iteration at 8 agents and 100 frontier clusters, model build and solve
     separately (``bench_ip``'s seeded instances and printout; target median <= 50 ms), with
     plain HiGHS and the incremental greedy on the same instances as baselines;
   * the whole coordinator iteration on the default world (``office_desks``, 3 UGVs +
     2 MAVs, ``--timing-runs`` seeds, one run at a time): median over every iteration of
     every run (target <= 200 ms), with the incremental allocator's median on the same
     seeds as the baseline (the ratio shows what the IP adds to an iteration).
2. **Quality**: ``ip`` and ``incremental`` over ``--runs`` seeded start poses on every world
   and UGV count (default: the three built-in building maps with desks, 2..6 UGVs + 2 MAVs =
   4-8 agents): the table per map and agent count with the ip / incremental ratio of mean
   total distance (target <= 0.90) and whether every run completed.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

from experiments.allocation import run_experiment
from experiments.allocation_config import AllocationConfig, RunSpec, parse_counts
from experiments.allocation_rows import RunOutcome
from experiments.allocation_run import run_one
from experiments.allocation_summary import compare, report, summarise
from experiments.tables import as_dicts, write_rows
from sims.worlds import DEMO_WORLD

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_ip  # a sibling script, not a package: found through the path above
from bench_args import at_least

#: Issue 10's budgets.
IP_BUDGET_MS = 50.0
ITERATION_BUDGET_MS = 200.0


def _iteration_times(allocator: str, seeds: int) -> tuple[list[float], list[RunOutcome]]:
    outcomes = [
        run_one(RunSpec(world=DEMO_WORLD, ugvs=3, mavs=2, allocator=allocator, seed=s))
        for s in range(seeds)
    ]
    return [it.iteration_time_s for o in outcomes for it in o.iterations], outcomes


def timing(ip_instances: int, runs: int) -> None:
    """IP build/solve at 8 agents x 100 goals, then the coordinator iteration."""
    print(f"== IP per iteration, 8 agents, 100 goals (bench_ip, {ip_instances} instances)")
    bench_ip.main(["--instances", str(ip_instances), "--cvxpy", "3"])
    print(f"\n== coordinator iteration, {DEMO_WORLD}, 3 UGVs + 2 MAVs, seeds 0..{runs - 1}")
    medians: dict[str, float] = {}
    for allocator in ("ip", "incremental"):
        t0 = time.perf_counter()
        times, outcomes = _iteration_times(allocator, runs)
        medians[allocator] = statistics.median(times) * 1e3
        planning = statistics.median(it.planning_time_s for o in outcomes for it in o.iterations)
        alloc = statistics.median(it.allocation_time_s for o in outcomes for it in o.iterations)
        done = sum(o.row.completed for o in outcomes)
        print(
            f"  {allocator:<12} iteration median {medians[allocator]:7.1f} ms "
            f"(p95 {statistics.quantiles(times, n=20)[-1] * 1e3:7.1f}) over {len(times)} "
            f"iterations; planning {planning * 1e3:6.1f} ms, allocator {alloc * 1e3:6.2f} ms; "
            f"completed {done}/{runs}; {time.perf_counter() - t0:.0f} s"
        )
    verdict = "met" if medians["ip"] <= ITERATION_BUDGET_MS else "NOT met"
    print(
        f"  ip / incremental iteration median = {medians['ip'] / medians['incremental']:.2f}x; "
        f"target ip median <= {ITERATION_BUDGET_MS:.0f} ms: {verdict}"
    )


def quality(cfg: AllocationConfig, out: Path | None) -> None:
    """Every run of ``cfg``; the comparison table and completion."""
    print(
        f"\n== quality: {list(cfg.worlds)} x UGVs {list(cfg.ugvs)} + {cfg.mavs} MAVs x "
        f"{cfg.runs} seeds x {list(cfg.allocators)}, {cfg.jobs} jobs"
    )
    t0 = time.perf_counter()
    done = [0]
    total = len(cfg.specs())

    def progress(outcome: RunOutcome) -> None:
        done[0] += 1
        r = outcome.row
        if not r.completed or done[0] % 10 == 0 or done[0] == total:
            print(
                f"  [{done[0]}/{total}] {r.world} {r.ugvs}+{r.mavs} {r.allocator} seed {r.seed}: "
                f"{r.total_distance_m:.1f} m, completed {r.completed} {r.stopped} {r.error}",
                flush=True,
            )

    outcomes = run_experiment(cfg, progress=progress)
    rows = [o.row for o in outcomes]
    print(f"  {total} runs in {time.perf_counter() - t0:.0f} s\n")
    print(report(rows))
    elevated = [r.coverage_elevated for r in rows if r.coverage_elevated is not None]
    if elevated:
        low = [r for r in rows if r.coverage_elevated is not None and r.coverage_elevated < 1.0]
        print(
            f"elevated coverage: min {min(elevated):.3f}, mean {statistics.fmean(elevated):.3f}; "
            f"{len(low)}/{len(rows)} completed-or-not runs below 1.0"
        )
    if out is not None:
        write_rows(out / "bench_allocation_runs.csv", as_dicts(rows))
        write_rows(out / "bench_allocation_summary.csv", summarise(rows))
        table = compare(rows)
        keys = list(dict.fromkeys(k for t in table for k in t))
        write_rows(
            out / "bench_allocation_compare.csv", [{k: t.get(k) for k in keys} for t in table]
        )
        print(f"wrote {out}/bench_allocation_*.csv")


def main(argv: list[str] | None = None) -> int:
    """Parse, time, explore, print."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    parser.add_argument("--worlds", default="small_house_desks,bookstore_desks,office_desks")
    parser.add_argument("--ugv", default="2..6", help="UGV counts (N, A..B or a comma list)")
    parser.add_argument("--mav", type=at_least(0), default=2, help="MAVs per run")
    parser.add_argument(
        "--runs", type=at_least(1), default=10, help="seeded start poses per setting"
    )
    parser.add_argument(
        "--jobs", type=at_least(1), default=os.cpu_count() or 1, help="worker processes"
    )
    parser.add_argument("--ip-instances", type=at_least(1), default=30, help="bench_ip instances")
    parser.add_argument(
        "--timing-runs", type=at_least(1), default=3, help="seeds of the iteration timing"
    )
    parser.add_argument("--out", type=Path, default=None, help="also write the CSV tables here")
    parser.add_argument("--skip-quality", action="store_true", help="timing only")
    parser.add_argument("--skip-timing", action="store_true", help="quality only")
    args = parser.parse_args(argv)
    cfg = AllocationConfig(
        worlds=tuple(w.strip() for w in args.worlds.split(",") if w.strip()),
        ugvs=parse_counts(args.ugv, "--ugv"),
        mavs=args.mav,
        runs=args.runs,
        allocators=("ip", "incremental"),
        jobs=args.jobs,
    )
    if not args.skip_timing:
        timing(args.ip_instances, args.timing_runs)
    if not args.skip_quality:
        quality(cfg, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
