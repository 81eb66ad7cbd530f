"""Tracking benchmark: optimal solve time on 200 targets / 100 robots, local vs the authors.

Run: python benchmarks/bench_tracking.py [--all]. Prints (1) MILP build and solve medians,
cvxpy build vs direct HiGHS build and their ratio; (2) optimal and local (h = 2, e = 0.1)
coverage against the authors' t50_results.csv (a spread, or every instance with --all).
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import time

import numpy as np
from bench_args import at_least

from coordinator.tracking.generator import random_instance
from coordinator.tracking.milp import build_cvxpy, solve_highs
from coordinator.tracking.readers import load_problem
from coordinator.tracking.registry import SOLVERS
from coordinator.tracking.solver import SolverOptions
from experiments.data import SATA_DATA

SATA = SATA_DATA


def bench_optimal(reps: int) -> None:
    """Median build/solve of the MILP on 200 targets and 100 robots."""
    rng = np.random.default_rng(0)
    build, solve, cvx = [], [], []
    for _ in range(reps):
        p = random_instance(rng, robots=100, targets=200, degree=2.0)
        res = solve_highs(p)
        build.append(res.build_time_s)
        solve.append(res.solve_time_s)
        t0 = time.perf_counter()
        build_cvxpy(p)
        cvx.append(time.perf_counter() - t0)
    mb, ms, mc = (statistics.median(v) * 1e3 for v in (build, solve, cvx))
    print(f"optimal 200 targets / 100 robots, {reps} instances (degree 2)")
    print(f"  median highspy build {mb:.2f} ms, solve {ms:.2f} ms, total {mb + ms:.2f} ms")
    print(f"  median cvxpy build {mc:.2f} ms; cvxpy/highspy build ratio {mc / mb:.1f}x")
    print(f"  target total <= 50 ms: {'met' if mb + ms <= 50 else 'NOT met'}")


def bench_local(every: int) -> None:
    """Coverage of optimal and local vs the authors' results, per (degree, robots)."""
    with open(SATA / "t50_results.csv") as fh:
        rows = list(csv.DictReader(fh))[::every]
    table: dict[tuple[int, int], list[tuple[int, int, int, int]]] = {}
    opt_solver = SOLVERS["optimal"](SolverOptions())
    loc_solver = SOLVERS["local"](SolverOptions(h=2, epsilon=0.1))
    t0 = time.perf_counter()
    for row in rows:
        f = SATA / "t50" / f"t50d{row['degree']}" / f"{row['robots']}_50_{row['degree']}"
        p = load_problem(f / f"output_{row['instance_index']}.txt")
        opt, loc = opt_solver.solve(p).covered, loc_solver.solve(p).covered
        key = (int(row["degree"]), int(row["robots"]))
        table.setdefault(key, []).append(
            (opt, int(row["optimal_covered"]), loc, int(row["local_covered"]))
        )
    print(f"\n{len(rows)} instances in {time.perf_counter() - t0:.1f} s")
    print("deg robots  n | optimal (authors) | local h=2 (authors local)")
    all_loc, all_auth = [], []
    for (deg, nr), vals in sorted(table.items()):
        o, oa, lo, la = (statistics.mean(v[k] for v in vals) for k in range(4))
        all_loc += [v[2] for v in vals]
        all_auth += [v[3] for v in vals]
        print(f"{deg:3d} {nr:6d} {len(vals):2d} | {o:7.2f} ({oa:6.2f})   | {lo:7.2f} ({la:6.2f})")
    ml, ma = statistics.mean(all_loc), statistics.mean(all_auth)
    print(f"local mean {ml:.3f} vs authors' local {ma:.3f}: ratio {ml / ma:.3f}")


def main(argv: list[str] | None = None) -> int:
    """Run both benchmarks."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--all", action="store_true", help="all 300 instances (slow)")
    ap.add_argument("--reps", type=at_least(1), default=15)
    args = ap.parse_args(argv)
    bench_optimal(args.reps)
    if not (SATA / "t50_results.csv").is_file():
        print("SATA data not found; skipping the coverage table")
        return 0
    bench_local(1 if args.all else 5)
    return 0


if __name__ == "__main__":
    sys.exit(main())
