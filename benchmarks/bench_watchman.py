"""Watchman benchmark: thesis-sized random instances and GTSPLIB.

Instances follow thesis §2.5 (targets and depots drawn uniformly in free space, viewpoints a
uniform grid): ``|V| = 20, |X| = 10`` and ``|V| = 63, |X| = 15`` (thesis Table 2.1 and the
text after it: Concorde took 2.7 s, 2411 s with 1 robot and 1599 s with 3 robots).

Printed per instance: lengths, times, proven optimality and gaps, and ratios against
baselines measured in the same run: the heuristic against the best length found, and the
exact solver against the plain MILP (integer subtour separation only, no cluster-entry
cuts and no root min-cut loop). GTSPLIB results are compared with the published optima.

Usage: ``python benchmarks/bench_watchman.py [--seeds 3] [--own-limit 600] [--skip-gtsplib]``
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np
from bench_args import at_least, positive_s

from coordinator.watchman import (
    DepotMode,
    GtspInstance,
    GtspSolution,
    MilpSolver,
    RoutingSolver,
    make_solver,
    random_problem,
    read_gtsplib,
    reduce_to_gtsp,
)

GTSP = Path(__file__).resolve().parents[1] / "tests" / "data" / "gtsp"


def _exact(inst: GtspInstance, limit_s: float, strengthen: bool = True) -> GtspSolution:
    seed = RoutingSolver(time_limit_s=min(limit_s / 10, max(0.1, 0.02 * inst.n)), bound_fraction=0)
    return MilpSolver(time_limit_s=limit_s, warm_start=seed, strengthen=strengthen).solve(inst)


def _fmt(sol: GtspSolution) -> str:
    proof = "optimal" if sol.proven_optimal else f"gap {100 * sol.gap:.2f}%"
    return f"{sol.cost:10.3f}  {sol.solve_time_s:7.2f} s  {proof}"


def small_instances(seeds: int) -> None:
    """|V| = 20, |X| = 10, one robot: exact solver, target <= 2 s; plain MILP baseline."""
    print("\n|V|=20 |X|=10, 1 robot (target: proven optimal <= 2 s)")
    for seed in range(seeds):
        problem = random_problem(np.random.default_rng(seed), nx=5, ny=4, targets=10, depots=1)
        inst = reduce_to_gtsp(problem, 1, DepotMode.SAME).instance
        ours = _exact(inst, 30.0)
        plain = _exact(inst, 30.0, strengthen=False)
        ratio = plain.solve_time_s / max(ours.solve_time_s, 1e-9)
        print(f"  seed {seed}: exact {_fmt(ours)} | plain MILP {_fmt(plain)}", end="")
        print(f" | time ratio {ratio:.1f}x")


def large_instances(seeds: int, own_limit_s: float) -> None:
    """|V| = 63, |X| = 15 with 1 and 3 robots."""
    print("\n|V|=63 |X|=15 (targets: heuristic within 1% in <= 10 s; exact <= 60 s)")
    cases = [
        (1, DepotMode.SAME, 60.0),
        (3, DepotMode.INTERCHANGEABLE, 60.0),
        (3, DepotMode.OWN, own_limit_s),
    ]
    for seed in range(seeds):
        problem = random_problem(np.random.default_rng(seed), nx=9, ny=7, targets=15, depots=3)
        for m, mode, limit in cases:
            inst = reduce_to_gtsp(problem, m, mode).instance
            t0 = time.perf_counter()
            heur = RoutingSolver(time_limit_s=10.0).solve(inst)
            exact = _exact(inst, limit)
            best = min(heur.cost, exact.cost)
            print(
                f"  seed {seed} m={m} {mode.value:15s} n={inst.n:2d}: heuristic {_fmt(heur)} "
                f"(x{heur.cost / best:.4f} of best) | exact {_fmt(exact)} "
                f"| wall {time.perf_counter() - t0:.1f} s"
            )


def gtsplib(limit_s: float) -> None:
    """Every GTSPLIB instance: heuristic (baseline), general MILP and the exact dispatcher.

    The exact dispatcher (``make_solver("exact")``) takes the symmetric fast path on the
    symmetric instances; the general MILP is shown for comparison. Target: the optimum
    within 10 s each.
    """
    table = GTSP / "values.csv"
    if not table.exists():
        print("\nGTSPLIB data not found; skipped")
        return
    print(f"\nGTSPLIB (target: optimum within 10 s; limit {limit_s:.0f} s)")
    print(
        f"  {'instance':11s} {'opt':>7s} | {'heuristic (limit)':>24s} | "
        f"{'general MILP':>34s} | {'exact (dispatch)':>34s} | speed-up"
    )
    with table.open() as fh:
        rows = list(csv.DictReader(fh))
    for row in rows:
        lib = read_gtsplib(GTSP / f"{row['instance']}.gtsp")
        opt = float(row["value"])
        heur = RoutingSolver(time_limit_s=limit_s, bound_fraction=0).solve(lib.instance)
        general = _exact(lib.instance, limit_s)
        fast = make_solver("exact", limit_s, lib.instance.n).solve(lib.instance)
        ratio = general.solve_time_s / max(fast.solve_time_s, 1e-9)
        print(
            f"  {row['instance']:11s} {opt:7.0f} | {heur.cost:8.0f} x{heur.cost / opt:.4f}"
            f" {heur.solve_time_s:5.1f} s | {_fmt(general)} x{general.cost / opt:.4f}"
            f" | {_fmt(fast)} x{fast.cost / opt:.4f} {fast.solver:8s} | {ratio:5.1f}x"
        )


def main() -> None:
    """Run the benchmark sections."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=at_least(1), default=3)
    ap.add_argument("--own-limit", type=positive_s, default=600.0)
    ap.add_argument("--gtsplib-limit", type=positive_s, default=10.0)
    ap.add_argument("--skip-gtsplib", action="store_true")
    ap.add_argument("--skip-large", action="store_true")
    args = ap.parse_args()
    small_instances(args.seeds)
    if not args.skip_large:
        large_instances(args.seeds, args.own_limit)
    if not args.skip_gtsplib:
        gtsplib(args.gtsplib_limit)


if __name__ == "__main__":
    main()
