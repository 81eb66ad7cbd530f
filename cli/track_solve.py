"""``tandem-sim track-solve``: solve one tracking (SATA) instance and write a JSON summary."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from coordinator.tracking import ALGORITHMS, TrackingError, load_problem, make_solver

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``track-solve`` sub-command."""
    p = subparsers.add_parser("track-solve", help="solve a multi-target tracking instance")
    p.add_argument("file", type=Path, help="output_k.txt, the authors' YAML or tandem's format")
    p.add_argument("--algorithm", choices=ALGORITHMS, default="optimal")
    p.add_argument("--h", type=int, default=2, help="layers of the local algorithm (>= 1)")
    p.add_argument("--epsilon", type=float, default=0.1, help="local algorithm grid step (> 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random algorithm")
    p.add_argument("--json", type=Path, required=True, help="where to write the summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Solve and write {covered, objective, chosen, solve_time_s, rounds, proven_optimal}."""
    try:
        problem = load_problem(args.file)
        solver = make_solver(args.algorithm, h=args.h, epsilon=args.epsilon, seed=args.seed)
        sol = solver.solve(problem)
    except TrackingError as exc:
        print(f"track-solve: {exc}", file=sys.stderr)
        return 2
    summary = {
        "covered": sol.covered,
        "objective": sol.objective,
        "chosen": {str(r): p for r, p in sorted(sol.chosen.items())},
        "solve_time_s": sol.solve_time_s,
        "rounds": sol.rounds,
        "proven_optimal": sol.proven_optimal,
    }
    try:
        args.json.write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    except OSError as exc:
        print(f"track-solve: cannot write {args.json}: {exc.strerror}", file=sys.stderr)
        return 2
    return 0
