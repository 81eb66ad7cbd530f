"""``tandem-sim track-solve``: solve one tracking (SATA) instance and write a JSON summary."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cli.common import USER_ERRORS, HelpFormatter, fail
from coordinator.tracking import SOLVERS, SolverOptions, load_problem

__all__ = ["add_local_arguments", "register", "run"]

PROG = "tandem-sim track-solve"


def add_local_arguments(parser: argparse.ArgumentParser) -> None:
    """``--h`` and ``--epsilon``, the local algorithm's flags (the same in every command)."""
    d = SolverOptions()
    parser.add_argument("--h", type=int, default=d.h, help="layers of the local algorithm (>= 1)")
    parser.add_argument(
        "--epsilon", type=float, default=d.epsilon, help="local algorithm grid step (> 0)"
    )


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``track-solve`` sub-command."""
    p = subparsers.add_parser(
        "track-solve",
        help="solve a multi-target tracking instance",
        description="Solve one SATA instance (thesis ch. 3) and write a JSON summary.",
        formatter_class=HelpFormatter,
    )
    p.add_argument("file", type=Path, help="output_k.txt, the authors' YAML or tandem's format")
    p.add_argument("--algorithm", choices=list(SOLVERS), default="optimal", help="the solver")
    add_local_arguments(p)
    p.add_argument("--seed", type=int, default=0, help="seed of the random algorithm")
    p.add_argument("--json", type=Path, required=True, help="where to write the summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Solve and write {covered, objective, chosen, solve_time_s, rounds, proven_optimal}."""
    options = SolverOptions(h=args.h, epsilon=args.epsilon, seed=args.seed)
    try:
        problem = load_problem(args.file)
        solution = SOLVERS[args.algorithm](options).solve(problem)
    except USER_ERRORS as exc:  # a file or solver error (TrackingError is a CoordinatorError)
        return fail(PROG, exc)
    try:
        args.json.write_text(json.dumps(solution.to_dict(), indent=1) + "\n", encoding="utf-8")
    except OSError as exc:
        return fail(PROG, f"cannot write {args.json}: {exc.strerror}")
    proof = ", proven optimal" if solution.proven_optimal else ""
    print(
        f"{solution.covered} targets covered (objective {solution.objective:g}{proof}), "
        f"{solution.rounds} rounds, {solution.solve_time_s:.3f} s ({args.algorithm}); "
        f"wrote {args.json}"
    )
    return 0
