"""``tandem-sim watchman``: plan inspection tours for a problem file or a GTSPLIB instance.

Writes ``{tours, total_length, seen_targets, proven_optimal, gap, solve_time_s}`` (plus
``lower_bound``, ``rounding_error_bound``, ``solver``, ``found_by``, ``time_to_best_s``,
``wall_time_s``) as JSON. ``--time-limit`` bounds the wall time of the whole solve, any warm
start included; ``solver`` names the solver that returned the tours, ``found_by`` the one
that produced them and ``time_to_best_s`` when it did (seconds into the solve);
``wall_time_s`` is the command's own wall time from reading the file to the answer. For a
``.gtsp`` file the one tour holds 1-based GTSPLIB vertex ids and ``total_length`` uses
TSPLIB distances; ``seen_targets`` then lists the (1-based) sets visited.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any, Protocol

from cli.common import HelpFormatter, fail
from coordinator.errors import CoordinatorError
from coordinator.watchman import (
    SOLVERS,
    DepotMode,
    check_solution,
    load_problem,
    make_solver,
    plan_inspection,
    read_gtsplib,
)

PROG = "tandem-sim watchman"


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``watchman`` sub-command."""
    p = subparsers.add_parser(
        "watchman",
        help="multi-robot watchman routes (problem file or GTSPLIB .gtsp)",
        description="Plan inspection tours that see every target; write them as JSON and "
        "print one result line.",
        formatter_class=HelpFormatter,
    )
    p.add_argument("file", type=Path, help="problem file (.yaml/.json) or GTSPLIB .gtsp")
    p.add_argument("--robots", type=int, default=1, help="number of robots (problem files)")
    p.add_argument(
        "--depots",
        choices=[m.value for m in DepotMode],
        default=DepotMode.SAME.value,
        help="depot scenario (thesis §2.4); 'own' = each robot returns to its start",
    )
    p.add_argument(
        "--solver", choices=list(SOLVERS), default="exact", help="GTSP solver (registry name)"
    )
    p.add_argument("--time-limit", type=float, default=60.0, help="wall time of the whole solve, s")
    p.add_argument("--json", type=Path, required=True, help="output JSON file")
    p.set_defaults(func=run)


class _Solved(Protocol):
    """What a GTSP solution and an inspection plan both say about their proof."""

    @property
    def proven_optimal(self) -> bool: ...
    @property
    def gap(self) -> float: ...
    @property
    def has_bound(self) -> bool: ...
    @property
    def lower_bound(self) -> float: ...
    @property
    def solve_time_s(self) -> float: ...
    @property
    def rounding_error_bound(self) -> float: ...
    @property
    def solver(self) -> str: ...


def _proof(result: _Solved) -> dict[str, Any]:
    """The JSON fields of a result's optimality proof: gap and bound are null without a bound
    (never 0, which would claim a proof)."""
    return {
        "proven_optimal": result.proven_optimal,
        "gap": result.gap if result.has_bound else None,
        "solve_time_s": result.solve_time_s,
        "lower_bound": result.lower_bound if result.has_bound else None,
        "rounding_error_bound": result.rounding_error_bound,
        "solver": result.solver,
    }


def _solve(args: argparse.Namespace) -> dict[str, Any]:
    if args.file.suffix.lower() == ".gtsp":
        lib = read_gtsplib(args.file)
        sol = make_solver(args.solver, args.time_limit, lib.instance.n).solve(lib.instance)
        check_solution(lib.instance, sol.routes, sol.finishes)
        visited = set(sol.routes[0])
        sets = [k + 1 for k, c in enumerate(lib.instance.clusters) if visited.intersection(c)]
        return {
            "tours": [[v + 1 for v in sol.routes[0]]],
            "total_length": sol.cost,
            "seen_targets": sets,
            **_proof(sol),
            "found_by": sol.producer,
            "time_to_best_s": sol.time_to_best_s,
            "instance": lib.name,
        }
    problem = load_problem(args.file)
    solver = make_solver(args.solver, args.time_limit, len(problem.viewpoints))
    plan = plan_inspection(problem, args.robots, DepotMode(args.depots), solver)
    return {
        "tours": [list(t) for t in plan.tours],
        "total_length": plan.total_length,
        "seen_targets": list(plan.seen_targets),
        **_proof(plan),
        "found_by": plan.found_by or plan.solver,
        "time_to_best_s": plan.time_to_best_s,
        "depots": args.depots,
        "paths": [[list(p) for p in path] for path in plan.paths],
    }


def run(args: argparse.Namespace) -> int:
    """Solve and write the JSON; exit code 0 on success, 2 on bad input."""
    if args.robots < 1:
        return fail(PROG, f"--robots must be >= 1, got {args.robots}")
    if not args.time_limit > 0:
        return fail(PROG, f"--time-limit must be > 0, got {args.time_limit}")
    if args.file.suffix.lower() == ".gtsp" and args.robots != 1:
        return fail(PROG, f"a GTSPLIB instance is a single tour; drop --robots (got {args.robots})")
    t0 = time.perf_counter()
    try:
        out = _solve(args)
    except CoordinatorError as exc:
        return fail(PROG, exc)
    out["wall_time_s"] = time.perf_counter() - t0
    try:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    except OSError as exc:
        return fail(PROG, f"cannot write {args.json}: {exc.strerror}")
    proof = (
        "proven optimal"
        if out["proven_optimal"]
        else ("no bound" if out["gap"] is None else f"gap {100 * out['gap']:.2f}%")
    )
    found = out["time_to_best_s"]
    when = "" if found is None else f" at {found:.2f} s"
    print(
        f"{len(out['tours'])} tour(s), length {out['total_length']:.3f}, {proof}, "
        f"{out['solve_time_s']:.2f} s ({out['solver']}; tour by {out['found_by']}{when}); "
        f"wrote {args.json}"
    )
    return 0
