"""``tandem-sim``: simulated fleets, planners and experiments from one command.

Sub-commands: ``explore`` (a fleet of UGVs exploring a world), the planners' commands
(``watchman``, ``track-solve``, ``inspect``, ``track``) and ``experiment NAME``.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from cli.common import (
    USER_ERRORS,
    CliError,
    HelpFormatter,
    StopSignal,
    check_out_dir,
    configure_logging,
    exit_process,
    fail,
    stop_on_signals,
)
from cli.flags import (
    add_config_file,
    add_list_worlds,
    add_vehicle_arguments,
    add_version,
    config_from_args,
)
from coordinator.allocation import ALLOCATORS
from coordinator.services.exploration import RunResult
from coordinator.services.team import natural_key
from experiments.errors import ExperimentError
from sims.errors import SimError
from sims.fleet_errors import FleetStoppedError
from sims.scenario import ExploreScenario
from sims.worlds import DEMO_WORLD

#: User errors of the simulation commands (exit 2, no traceback).
SIM_ERRORS: tuple[type[Exception], ...] = (*USER_ERRORS, SimError, ExperimentError)

DESCRIPTION = """\
Simulated fleets, planners and experiments. Run 'tandem-sim COMMAND --help' for a command.

example:
  tandem-sim explore --world room_with_corner --ugv 3 --out out"""
#: Sub-commands that other modules add: name -> module with a ``register(subparsers)``.
COMMAND_MODULES = {
    "watchman": "cli.watchman",
    "track-solve": "cli.track_solve",
    "inspect": "cli.inspection",
    "track": "cli.track",
}
#: Modules that add a sub-command of ``tandem-sim experiment``.
EXPERIMENT_MODULES = (
    "cli.experiment_allocation",
    "cli.experiment_gtsplib",
    "cli.experiment_teams",
    "cli.experiment_tracking",
    "cli.experiment_watchman",
)

#: The quick start: UGVs and MAVs on a world with desks, allocated by the integer program.
DEMO_MAVS = 2
DEMO_ALLOCATOR = "ip"

#: ``explore`` flags and the ExploreScenario fields they set.
_SCENARIO_FLAGS = {
    "world": "world",
    "ugv": "ugvs",
    "mav": "mavs",
    "furnish": "furnish",
    "mav_altitude_m": "mav_altitude_m",
    "allocator": "allocator",
    "seed": "seed",
    "max_iterations": "max_iterations",
    "robot_radius_m": "robot_radius_m",
    "speed_mps": "speed_mps",
    "laser_range_m": "laser_range_m",
    "horizon_m": "horizon_m",
    "teams": "teams",
    "comm": "comm",
}


def _register_explore(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    defaults = ExploreScenario(world=DEMO_WORLD)
    parser = subparsers.add_parser(
        "explore",
        help="UGVs and MAVs explore a world",
        description=(
            "A simulated fleet of UGVs (the floor) and MAVs (surfaces above it: desks,\n"
            "tables) explores a world; writes summary.json and map.png."
        ),
        formatter_class=HelpFormatter,
    )
    parser.add_argument(
        "--world",
        default=DEMO_WORLD,
        help="built-in world name (--list-worlds), map_server YAML or world file (docs/worlds.md)",
    )
    parser.add_argument("--ugv", type=int, default=defaults.ugvs, help="number of UGVs")
    parser.add_argument(
        "--mav",
        type=_mav_count,
        default="auto",
        help=f"number of MAVs, each starting with and following a UGV; auto: {DEMO_MAVS} on "
        "a world with desks or with --furnish, else 0",
    )
    parser.add_argument(
        "--furnish",
        type=int,
        default=0,
        metavar="N",
        help="place N more desks/tables (seeded by --seed) in the world's free floor",
    )
    parser.add_argument(
        "--mav-altitude-m",
        type=float,
        default=defaults.mav_altitude_m,
        help="the MAVs' flight altitude (above every desk)",
    )
    parser.add_argument(
        "--allocator",
        choices=sorted(ALLOCATORS),
        default=DEMO_ALLOCATOR,
        help="how frontiers are assigned: the integer program of Dewan et al. 2013 (ip), "
        "its incremental greedy baseline, or each robot's nearest frontier",
    )
    parser.add_argument("--seed", type=int, default=defaults.seed, help="seed of the start poses")
    parser.add_argument(
        "--max-iterations", type=int, default=defaults.max_iterations, help="stop after this many"
    )
    add_vehicle_arguments(
        parser,
        vehicle="UGV",
        robot_radius_m=defaults.robot_radius_m,
        speed_mps=defaults.speed_mps,
        laser_range_m=defaults.laser_range_m,
        horizon_m=defaults.horizon_m,
    )
    parser.add_argument(
        "--teams",
        default=defaults.teams,
        metavar="off|auto|K",
        help="team mode (Dewan et al. 2013 IV): off (one central planner), auto (split UGVs "
        "farther apart than the comm range) or K teams; each team plans on its own map",
    )
    parser.add_argument(
        "--comm",
        default=defaults.comm,
        metavar="SPEC",
        help="communication model: ideal, or range:R[,los][,loss:P] (links up within R m, "
        "with los only in line of sight through walls; a share P of messages lost, seeded "
        "by --seed)",
    )
    add_config_file(parser, "ExploreScenario")
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the results")
    parser.add_argument(
        "--save-map",
        default=None,
        metavar="PREFIX",
        help="also write the merged map as map_server PREFIX.yaml + PREFIX.pgm",
    )
    parser.add_argument(
        "--processes", action="store_true", help="one OS process per vehicle + coordinator"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--record", type=Path, default=None, metavar="FILE", help="record the bus to this MCAP file"
    )
    parser.add_argument(
        "--live", action="store_true", help="serve the Foxglove live view on ws://localhost:8765"
    )
    add_list_worlds(parser)
    parser.set_defaults(func=_run_explore, parser=parser)


def _mav_count(text: str) -> int | str:
    """``--mav``: a count, or ``auto``."""
    if text == "auto":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number of MAVs or auto, got {text!r}"
        ) from None


def _scenario(args: argparse.Namespace, argv: Sequence[str]) -> ExploreScenario:
    """The scenario: the --config file (if any), then every flag given explicitly."""
    flags = dict(_SCENARIO_FLAGS)
    if args.mav == "auto":
        del flags["mav"]  # the count follows from the world, below
    scenario = config_from_args(
        ExploreScenario, args, argv, args.parser, flags, file_defaults={"world": args.world}
    )
    if args.mav == "auto" and args.config is None:
        from sims.scenario import scenario_world

        furnished = scenario.furnish > 0 or bool(scenario_world(scenario).regions)
        scenario = dataclasses.replace(scenario, mavs=DEMO_MAVS if furnished else 0)
    return scenario


def _run_explore(args: argparse.Namespace, argv: Sequence[str]) -> int:
    stop = stop_on_signals()
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from experiments.plots.explore import draw_map
    from sims.explore import explore

    scenario = _scenario(args, argv)
    check_out_dir(args.out)
    if (args.record is not None or args.live) and args.processes:
        raise CliError("--record and --live run the fleet in this process: drop --processes")
    if args.record is not None and args.record.exists():
        raise CliError(f"--record {args.record} exists (give another file, or remove it)")
    if args.save_map is not None:
        check_out_dir(Path(args.save_map).parent)
    with Progress(
        TextColumn("exploring"),
        BarColumn(),
        TextColumn("{task.percentage:>5.1f}% floor  it {task.fields[it]}"),
        TimeElapsedColumn(),
        disable=args.no_progress or args.processes,
    ) as bar:
        task = bar.add_task("explore", total=100.0, it=0)

        def progress(coverage: float, iterations: int) -> None:
            bar.update(task, completed=100.0 * coverage, it=iterations)

        try:
            if args.record is not None or args.live:
                from cli.record import explore_recorded

                run = explore_recorded(
                    scenario, record=args.record, live=args.live, progress=progress, stop=stop
                )
            else:
                run = explore(scenario, processes=args.processes, progress=progress, stop=stop)
        except FleetStoppedError as exc:
            if not stop.by_signal:
                raise
            print(f"tandem-sim: stopped by {stop.name}: {exc}; nothing to write", file=sys.stderr)
            return stop.exit_code
    summary = run.summary()
    summary["stopped"] = _stopped_by(run.result, stop)
    summary_path = args.out / "summary.json"
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    map_path = draw_map(run.result, summary, args.out / "map.png")
    _print_table(summary)
    written = [str(summary_path), str(map_path)]
    if args.save_map is not None:
        from gridmap.map_server import save_map
        from gridmap.occupancy import OccupancyMap

        merged = OccupancyMap(geometry=run.result.geometry, cells=run.result.cells)
        written += [str(p) for p in save_map(merged, args.save_map)]
    print("wrote " + ", ".join(written))
    if stop.by_signal:
        print(
            f"tandem-sim: stopped by {stop.name}; the results so far are written", file=sys.stderr
        )
        return stop.exit_code
    return 0 if run.result.completed else 1


def _stopped_by(result: RunResult, stop: StopSignal) -> str | None:
    """Why an incomplete run ended (None: completed): "signal" when this command was
    stopped, else the coordinator's word (``RunResult.stopped``: "max_iterations",
    "unallottable", "no_agents", "no_mavs")."""
    if stop.by_signal:
        return "signal"
    return None if result.completed else result.stopped


def _print_table(summary: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"tandem explore — {summary['world']} (seed {summary['seed']})")
    table.add_column("agent")
    table.add_column("kind")
    table.add_column("distance [m]", justify="right")
    for agent in sorted(summary["agents"], key=lambda a: natural_key(a["id"])):
        table.add_row(agent["id"], agent["kind"], f"{agent['distance_m']:.2f}")
    table.add_section()
    table.add_row("total", "", f"{summary['total_distance_m']:.2f}")
    console = Console()
    console.print(table)
    it = summary["iteration_time_s"]
    coverage = summary["coverage"]
    elevated = coverage.get("elevated")
    console.print(
        f"completed: {summary['completed']}  iterations: {summary['iterations']}  "
        f"floor coverage: {coverage['floor']:.1%}  "
        + ("" if elevated is None else f"elevated coverage: {elevated:.1%}  ")
        + f"iteration median/p95: {it['median'] * 1e3:.1f}/{it['p95'] * 1e3:.1f} ms  "
        f"wall: {summary['wall_time_s']:.1f} s"
    )


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``tandem-sim`` parser.

    Args:
        command: a sub-command's name: only that one is registered, so a run imports only
            the modules it needs (the other commands' solvers and experiments cost ~0.6 s of
            imports before an exploration starts). None or any other word: all of them
            (``--help``, a mistyped command).
    """
    parser = argparse.ArgumentParser(
        prog="tandem-sim", description=DESCRIPTION, formatter_class=HelpFormatter
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress (INFO)")
    add_version(parser)
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    every = command not in {"explore", "experiment", *COMMAND_MODULES}
    if every or command == "explore":
        _register_explore(subparsers)
    for name, module in COMMAND_MODULES.items():
        if every or command == name:
            importlib.import_module(module).register(subparsers)
    if every or command == "experiment":
        _register_experiments(subparsers)
    return parser


def _register_experiments(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    experiment = subparsers.add_parser(
        "experiment",
        help="reproduce a paper's figures: allocation, gtsplib, tracking, watchman",
        description="Sweeps that reproduce the papers' figures and tables, as CSV and PNG.",
        formatter_class=HelpFormatter,
    )
    experiments = experiment.add_subparsers(dest="experiment", required=True, metavar="NAME")
    for name in EXPERIMENT_MODULES:
        importlib.import_module(name).register(experiments)


def _command(words: Sequence[str]) -> str | None:
    """The sub-command's name: the first word that is not an option (the top-level options
    take no value)."""
    return next((w for w in words if not w.startswith("-")), None)


def _old_spellings(argv: Sequence[str]) -> list[str]:
    """``experiment-NAME`` (the spelling before this release) is ``experiment NAME``."""
    words = list(argv)
    for i, word in enumerate(words):
        if word.startswith("-"):
            continue
        if word.startswith("experiment-"):
            name = word.removeprefix("experiment-")
            warnings.warn(
                f"'{word}' is now 'experiment {name}'; the old spelling goes next release",
                FutureWarning,
                stacklevel=2,
            )
            return [*words[:i], "experiment", name, *words[i + 1 :]]
        break
    return words


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tandem-sim``."""
    words = list(sys.argv[1:] if argv is None else argv)
    words = _old_spellings(words)
    parser = build_parser(_command(words))
    args = parser.parse_args(words)
    configure_logging(args.verbose)
    try:
        if args.func is _run_explore:
            explored: int = _run_explore(args, words)
            return explored
        code: int = args.func(args)
    except SIM_ERRORS as exc:
        return fail("tandem-sim", exc)
    except KeyboardInterrupt:
        return fail("tandem-sim", "interrupted")
    return code


def run() -> NoReturn:
    """The console script: :func:`main`, then a hard exit with its code (see ``exit_process``)."""
    exit_process(main)


if __name__ == "__main__":
    run()
