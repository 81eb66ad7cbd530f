"""GTSP heuristics side by side at equal wall time, and the exact solver's proofs.

Candidates, each given the same wall time ``--time`` for the whole solve:

* ``pyvrp``: :class:`PyVrpSolver` (PyVRP's iterated local search on client groups), the
  registry's ``heuristic``;
* ``ortools``: :class:`RoutingSolver` (OR-Tools guided local search), the baseline and the
  heuristic before PyVRP;
* ``ortools+ils``: OR-Tools for a tenth of the time, then :class:`GtspLocalSearch` (the
  numpy GLNS-style removal/insertion search) for the rest (symmetric closed tours only).

Sections: every GTSPLIB file in tests/data/gtsp (gap to the best known value of
values.csv, time to best where the solver reports it); a generated 89-cluster/442-node
instance (the size of GTSPLIB's 89pcb442, which is not on this machine; gap to the best of
all runs); thesis-sized watchman instances (|V| = 63, |X| = 15, 1 and 3 robots; ratio to the
best of the two); the exact solver (``make_solver("exact")``) on every GTSPLIB instance of
at most 40 clusters (target: proven optimal in <= 10 s each).

GLNS (Smith and Imeson, Comput. Oper. Res. 87, 2017) is the published reference: the GTSPLIB
section prints its figures per instance from :data:`GLNS_PUBLISHED`, ``n/a`` where the table
gives none here.

Usage: ``python benchmarks/bench_gtsp.py [--time 5] [--seeds 1] [--skip-watchman] ...``
"""

from __future__ import annotations

import argparse
import csv
import statistics
from collections.abc import Callable
from pathlib import Path

import numpy as np
from bench_args import at_least, positive_s

from coordinator.watchman import (
    DepotMode,
    GtspInstance,
    GtspLocalSearch,
    GtspSolution,
    RoutingSolver,
    make_solver,
    random_problem,
    read_gtsplib,
    reduce_to_gtsp,
)
from coordinator.watchman.gtsplib import tsplib_distances
from coordinator.watchman.pyvrp_solver import HeuristicSolver, PyVrpSolver

GTSP = Path(__file__).resolve().parents[1] / "tests" / "data" / "gtsp"
#: GLNS's published figures per GTSPLIB instance, default setting: (mean gap to the best
#: known, %; mean time, s). Source: S. L. Smith and F. Imeson, "GLNS: An effective large
#: neighborhood search heuristic for the Generalized Traveling Salesman Problem", Comput.
#: Oper. Res. 87 (2017) 1-19, GTSPLIB results table. Left empty: only the opening pages of
#: the paper could be read when this was written, not its tables, and figures are never
#: filled in from memory or from third-party summaries; every row prints "n/a" until an
#: entry is added from the table itself.
GLNS_PUBLISHED: dict[str, tuple[float, float]] = {}
Candidate = Callable[[GtspInstance, float, int], GtspSolution]


def _pyvrp(inst: GtspInstance, t: float, seed: int) -> GtspSolution:
    return PyVrpSolver(time_limit_s=t, seed=seed).solve(inst)


def _ortools(inst: GtspInstance, t: float, seed: int) -> GtspSolution:
    return RoutingSolver(time_limit_s=t, bound_fraction=0.0).solve(inst)


def _ortools_ils(inst: GtspInstance, t: float, seed: int) -> GtspSolution:
    search = GtspLocalSearch(
        seed=RoutingSolver(time_limit_s=t / 10, bound_fraction=0.0),
        time_limit_s=0.9 * t,
        max_stall=10**9,
        rng=np.random.default_rng(seed),
    )
    return search.solve(inst)


CANDIDATES: dict[str, Candidate] = {
    "pyvrp": _pyvrp,
    "ortools": _ortools,
    "ortools+ils": _ortools_ils,
}


def _cell(sol: GtspSolution, ref: float) -> str:
    found = sol.time_to_best_s if sol.time_to_best_s is not None else sol.solve_time_s
    mark = "" if sol.time_to_best_s is not None else "*"
    return f"{sol.cost:8.0f} {100 * (sol.cost / ref - 1):6.2f}% {found:5.2f}{mark:1s}s"


def _glns(instance: str) -> str:
    """GLNS's published mean gap and time for ``instance``, or ``n/a``."""
    if instance not in GLNS_PUBLISHED:
        return "n/a"
    gap, time_s = GLNS_PUBLISHED[instance]
    return f"{gap:.2f}% {time_s:.2f}s"


def gtsplib(limit_s: float, seeds: int) -> None:
    """Every GTSPLIB instance: each candidate's tour, gap and time to best."""
    with (GTSP / "values.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    print(f"\nGTSPLIB, {limit_s:.0f} s each (* = time to best not reported: solve time)")
    head = " | ".join(f"{name:>24s}" for name in CANDIDATES)
    print(f"  {'instance':11s} {'best':>7s} | {head} | GLNS (published)")
    gaps: dict[str, list[float]] = {name: [] for name in CANDIDATES}
    for row in rows:
        lib = read_gtsplib(GTSP / f"{row['instance']}.gtsp")
        best = float(row["value"])
        for seed in range(seeds):
            cells = []
            for name, run in CANDIDATES.items():
                sol = run(lib.instance, limit_s, seed)
                gaps[name].append(100 * (sol.cost / best - 1))
                cells.append(f"{_cell(sol, best):>24s}")
            glns = _glns(row["instance"])
            print(f"  {row['instance']:11s} {best:7.0f} | {' | '.join(cells)} | {glns}")
    for name, g in gaps.items():
        print(f"  {name:12s} mean gap {statistics.mean(g):.3f}%  worst {max(g):.3f}%")


def clustered_instance(n: int, k: int, seed: int) -> GtspInstance:
    """Uniform points in a 1000 x 1000 square, EUC_2D distances, ``k`` clusters: farthest-
    point centres, every point in the cluster of its nearest centre."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 1000, size=(n, 2))
    d = tsplib_distances("EUC_2D", xy)
    centres = [int(rng.integers(n))]
    near = d[centres[0]].copy()
    while len(centres) < k:
        centres.append(int(np.argmax(near)))
        near = np.minimum(near, d[centres[-1]])
    owner = np.argmin(d[centres], axis=0)
    clusters = tuple(tuple(np.flatnonzero(owner == c).tolist()) for c in range(k))
    return GtspInstance(distance=d, clusters=clusters, exactly_one=True)


def synthetic(limit_s: float, seeds: int) -> None:
    """A generated 89-cluster, 442-node instance: gap to the best tour of all runs."""
    inst = clustered_instance(442, 89, 0)
    print(f"\nGenerated 89 clusters / 442 nodes (EUC_2D), {limit_s:.0f} s each")
    runs = [
        (name, seed, run(inst, limit_s, seed))
        for name, run in CANDIDATES.items()
        for seed in range(seeds)
    ]
    best = min(sol.cost for _, _, sol in runs)
    for name, seed, sol in runs:
        print(f"  {name:12s} seed {seed}: {_cell(sol, best)} (gap to the best of all runs)")


def watchman(limit_s: float, seeds: int) -> None:
    """Thesis-sized watchman GTSPs: PyVRP, OR-Tools and the registry's heuristic (PyVRP for
    a quarter of the time, then OR-Tools), ratio to the best of the three."""
    print(f"\nWatchman |V|=63 |X|=15, {limit_s:.0f} s each: length (ratio to the best)")
    cases = [(1, DepotMode.SAME), (3, DepotMode.INTERCHANGEABLE), (3, DepotMode.OWN)]
    worse = 0
    for seed in range(seeds):
        problem = random_problem(np.random.default_rng(seed), nx=9, ny=7, targets=15, depots=3)
        for m, mode in cases:
            inst = reduce_to_gtsp(problem, m, mode).instance
            p = _pyvrp(inst, limit_s, seed)
            o = _ortools(inst, limit_s, seed)
            h = HeuristicSolver(time_limit_s=limit_s, seed=seed, bound_fraction=0.0).solve(inst)
            ref = min(p.cost, o.cost, h.cost)
            worse += h.cost > o.cost + 1e-9
            print(
                f"  seed {seed} m={m} {mode.value:15s} pyvrp {p.cost:8.3f} x{p.cost / ref:.4f} "
                f"(best at {p.time_to_best_s or 0.0:.2f} s) | ortools {o.cost:8.3f} "
                f"x{o.cost / ref:.4f} | heuristic {h.cost:8.3f} x{h.cost / ref:.4f} ({h.solver})"
            )
    print(f"  heuristic longer than ortools on {worse} instance(s)")


def proofs(limit_s: float) -> None:
    """The exact solver on every GTSPLIB instance of at most 40 clusters."""
    with (GTSP / "values.csv").open() as fh:
        rows = [r for r in csv.DictReader(fh) if int(r["sets"]) <= 40]
    print(f"\nExact solver, limit {limit_s:.0f} s (target: proven optimal <= 10 s each)")
    for row in rows:
        lib = read_gtsplib(GTSP / f"{row['instance']}.gtsp")
        sol = make_solver("exact", limit_s, lib.instance.n).solve(lib.instance)
        proof = "proven optimal" if sol.proven_optimal else f"gap {100 * sol.gap:.2f}%"
        found = "" if sol.time_to_best_s is None else f" at {sol.time_to_best_s:.2f} s"
        print(
            f"  {row['instance']:11s} {float(row['value']):7.0f} | {sol.cost:7.0f} "
            f"{sol.solve_time_s:6.2f} s {proof:16s} ({sol.solver}; tour by "
            f"{sol.producer}{found})"
        )


def main() -> None:
    """Run the sections."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--time", type=positive_s, default=5.0, help="wall time per heuristic solve, s")
    ap.add_argument("--seeds", type=at_least(1), default=1, help="seeds per instance")
    ap.add_argument("--exact-limit", type=positive_s, default=30.0, help="exact solver limit, s")
    ap.add_argument("--skip-gtsplib", action="store_true")
    ap.add_argument("--skip-synthetic", action="store_true")
    ap.add_argument("--skip-watchman", action="store_true")
    ap.add_argument("--skip-proofs", action="store_true")
    args = ap.parse_args()
    if not args.skip_gtsplib:
        gtsplib(args.time, args.seeds)
    if not args.skip_synthetic:
        synthetic(args.time, args.seeds)
    if not args.skip_watchman:
        watchman(args.time, max(args.seeds, 3))
    if not args.skip_proofs:
        proofs(args.exact_limit)


if __name__ == "__main__":
    main()
