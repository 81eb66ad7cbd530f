"""``tandem-sim``: simulated fleets, planners and experiments from one command.

Sub-commands: ``explore`` (a fleet of UGVs exploring a world), and the commands that the
planner modules register (``watchman``, ``track-solve``, ...).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

from coordinator.allocation import ALLOCATORS
from coordinator.errors import CoordinatorError
from gridmap.errors import GridMapError
from protocol.errors import ProtocolError
from sims.errors import SimError
from sims.worlds import DEFAULT_WORLD

#: Modules with a ``register(subparsers)`` that adds their sub-commands.
COMMAND_MODULES = (
    "cli.watchman",
    "cli.track_solve",
    "cli.inspection",
    "cli.track",
    "cli.experiment_tracking",
    "cli.experiment_watchman",
)


def _register_explore(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser("explore", help="UGVs explore a world")
    parser.add_argument("--world", default=DEFAULT_WORLD, help="built-in name or map YAML")
    parser.add_argument("--ugv", type=int, default=3, help="number of UGVs")
    parser.add_argument("--allocator", choices=sorted(ALLOCATORS), default="nearest")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-iterations", type=int, default=500)
    parser.add_argument("--out", type=Path, default=Path("out"))
    parser.add_argument(
        "--processes", action="store_true", help="one OS process per vehicle + coordinator"
    )
    parser.add_argument("--no-progress", action="store_true")
    parser.set_defaults(func=_run_explore)


def _run_explore(args: argparse.Namespace) -> int:
    import numpy as np
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from coordinator.services.exploration import IterationInfo
    from gridmap.occupancy import reachable_free
    from protocol.grid import FREE
    from sims.fleet import ExploreScenario, run_in_process, run_processes
    from sims.summary import build_summary, print_table, write_outputs
    from sims.worlds import load_world

    scenario = ExploreScenario(
        world=args.world,
        ugvs=args.ugv,
        allocator=args.allocator,
        seed=args.seed,
        max_iterations=args.max_iterations,
    )
    truth = load_world(args.world)
    if args.processes:
        result = run_processes(scenario)
    else:
        from sims.fleet import resolve_starts

        starts = resolve_starts(scenario, truth)
        reachable = reachable_free(truth, [truth.geometry.world_to_cell(*s) for s in starts])
        total = max(int(reachable.sum()), 1)
        with Progress(
            TextColumn("exploring"),
            BarColumn(),
            TextColumn("{task.percentage:>5.1f}% floor  it {task.fields[it]}"),
            TimeElapsedColumn(),
            disable=args.no_progress,
        ) as bar:
            task = bar.add_task("explore", total=100.0, it=0)

            def progress(info: IterationInfo) -> None:
                known = info.known_cells
                if info.cells is not None:
                    known = int(np.count_nonzero((info.cells == FREE) & reachable))
                bar.update(task, completed=100.0 * min(known / total, 1.0), it=info.iteration + 1)

            result = run_in_process(scenario, progress=progress)
    summary = build_summary(
        result, truth, world=args.world, seed=args.seed, allocator=args.allocator
    )
    summary_path, map_path = write_outputs(summary, result, args.out)
    print_table(summary)
    print(f"wrote {summary_path} and {map_path}")
    return 0 if result.completed else 1


def build_parser() -> argparse.ArgumentParser:
    """The full ``tandem-sim`` parser."""
    parser = argparse.ArgumentParser(prog="tandem-sim", description=__doc__)
    parser.add_argument("-v", "--verbose", action="store_true")
    subparsers = parser.add_subparsers(dest="command", required=True)
    _register_explore(subparsers)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def _route_experiment(argv: Sequence[str]) -> list[str]:
    """``experiment NAME ...`` is the sub-command ``experiment-NAME ...``."""
    words = list(argv)
    for i, word in enumerate(words):
        if word.startswith("-"):
            continue
        if word == "experiment" and i + 1 < len(words) and not words[i + 1].startswith("-"):
            return [*words[:i], f"experiment-{words[i + 1]}", *words[i + 2 :]]
        break
    return words


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tandem-sim``."""
    parser = build_parser()
    args = parser.parse_args(_route_experiment(sys.argv[1:] if argv is None else argv))
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(asctime)s %(name)s %(message)s",
    )
    try:
        code: int = args.func(args)
    except (SimError, CoordinatorError, ProtocolError, GridMapError) as exc:
        print(f"tandem-sim: {exc}", file=sys.stderr)
        return 2
    return code


if __name__ == "__main__":
    raise SystemExit(main())
