"""``tandem-sim watchman``: plan inspection tours for a problem file or a GTSPLIB instance.

Writes ``{tours, total_length, seen_targets, proven_optimal, gap, solve_time_s}`` (plus
``lower_bound``, ``rounding_error_bound``, ``solver``) as JSON. For a ``.gtsp`` file the one
tour holds 1-based GTSPLIB vertex ids and ``total_length`` uses TSPLIB distances;
``seen_targets`` then lists the (1-based) sets visited.
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path
from typing import Any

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

log = logging.getLogger(__name__)


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``watchman`` sub-command."""
    p = subparsers.add_parser(
        "watchman", help="multi-robot watchman routes (problem file or GTSPLIB .gtsp)"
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
    p.add_argument("--time-limit", type=float, default=60.0, help="solver time limit, s")
    p.add_argument("--json", type=Path, required=True, help="output JSON file")
    p.set_defaults(func=run)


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
            "proven_optimal": sol.proven_optimal,
            "gap": sol.gap,
            "solve_time_s": sol.solve_time_s,
            "lower_bound": sol.lower_bound,
            "rounding_error_bound": sol.rounding_error_bound,
            "solver": sol.solver,
            "instance": lib.name,
        }
    problem = load_problem(args.file)
    solver = make_solver(args.solver, args.time_limit, len(problem.viewpoints))
    plan = plan_inspection(problem, args.robots, DepotMode(args.depots), solver)
    return {
        "tours": [list(t) for t in plan.tours],
        "total_length": plan.total_length,
        "seen_targets": list(plan.seen_targets),
        "proven_optimal": plan.proven_optimal,
        "gap": plan.gap,
        "solve_time_s": plan.solve_time_s,
        "lower_bound": plan.lower_bound,
        "rounding_error_bound": plan.rounding_error_bound,
        "solver": plan.solver,
        "depots": args.depots,
        "paths": [[list(p) for p in path] for path in plan.paths],
    }


def run(args: argparse.Namespace) -> int:
    """Solve and write the JSON; exit code 0 on success, 2 on bad input."""
    if args.robots < 1:
        log.error("--robots must be >= 1, got %d", args.robots)
        return 2
    if not args.time_limit > 0:
        log.error("--time-limit must be > 0, got %s", args.time_limit)
        return 2
    if args.file.suffix.lower() == ".gtsp" and args.robots != 1:
        log.error("a GTSPLIB instance is a single tour; drop --robots (got %d)", args.robots)
        return 2
    try:
        out = _solve(args)
    except CoordinatorError as exc:
        log.error("%s", exc)
        return 2
    try:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    except OSError as exc:
        log.error("cannot write %s: %s", args.json, exc)
        return 2
    return 0
