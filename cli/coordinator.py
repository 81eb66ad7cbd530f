"""``tandem-coordinator``: the exploration coordinator as one process (router by default).

Example::

    tandem-coordinator --world room_with_corner --expect 3 -l tcp/0.0.0.0:7447

``--world`` takes a map_server YAML (read through gridmap, no simulator needed) or the name
of a built-in world.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import logging
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import NoReturn

import numpy as np
import numpy.typing as npt

from cli.common import (
    USER_ERRORS,
    CliError,
    HelpFormatter,
    check_out_dir,
    configure_logging,
    exit_process,
    fail,
    is_map_path,
    is_world_file,
    load_occupancy,
    new_epoch,
    stop_on_signals,
)
from cli.flags import (
    add_bus_arguments,
    add_config_file,
    add_list_worlds,
    add_version,
    bus_config_from_args,
    config_from_args,
    flags_given,
)
from coordinator.allocation import ALLOCATORS, make_allocator
from coordinator.services.exploration import (
    CoordinatorConfig,
    ExplorationCoordinator,
    RunResult,
)
from coordinator.services.result_io import save_result
from coordinator.services.summary import build_summary
from gridmap.errors import GridMapError
from gridmap.fingerprint import map_fingerprint
from gridmap.occupancy import OccupancyMap
from protocol.bus import Bus

DESCRIPTION = """\
Run the exploration coordinator of one fleet: fuse the agents' maps, assign frontiers,
iterate until nothing reachable is left. It opens a Zenoh router session by default.

example:
  tandem-coordinator --world room_with_corner --expect 2 -l tcp/0.0.0.0:7447

--world takes a map_server YAML (read without the simulator) or a built-in world name."""
DEFAULT_LISTEN = "tcp/0.0.0.0:7447"
DEFAULT_WORLD = "room_with_corner"
PROG = "tandem-coordinator"
_DEFAULTS = CoordinatorConfig()
#: Flags that set CoordinatorConfig fields (``--config`` gives the rest).
_CONFIG_FLAGS = {
    "fleet": "fleet",
    "expect": "expected_agents",
    "max_iterations": "max_iterations",
    "join_timeout_s": "join_timeout_s",
    "report_timeout_s": "report_timeout_s",
    "stand_in_for": "stand_in_for",
}


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``tandem-coordinator``."""
    parser = argparse.ArgumentParser(
        prog=PROG, description=DESCRIPTION, formatter_class=HelpFormatter
    )
    parser.add_argument("--fleet", default=_DEFAULTS.fleet, help="fleet name (one key chunk)")
    parser.add_argument("--world", default=DEFAULT_WORLD, help="map YAML or built-in world name")
    parser.add_argument(
        "--expect", type=int, default=_DEFAULTS.expected_agents, help="agents to wait for"
    )
    parser.add_argument(
        "--allocator",
        choices=sorted(ALLOCATORS),
        default="ip",
        help="how frontiers are assigned: the integer program of Dewan et al. 2013 (ip), "
        "its incremental greedy baseline, or each robot's nearest frontier",
    )
    parser.add_argument(
        "--max-iterations", type=int, default=_DEFAULTS.max_iterations, help="stop after this many"
    )
    parser.add_argument(
        "--robot-radius-m",
        type=float,
        default=_DEFAULTS.exploration.robot_radius_m,
        help="radius the path costs are planned for",
    )
    parser.add_argument(
        "--join-timeout-s",
        type=float,
        default=_DEFAULTS.join_timeout_s,
        help="how long to wait for the expected agents",
    )
    parser.add_argument(
        "--report-timeout-s",
        type=float,
        default=_DEFAULTS.report_timeout_s,
        help="least wait for an iteration's reports; it goes on while reports still arrive "
        "(until a third of this passes without one)",
    )
    add_config_file(parser, "CoordinatorConfig")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="write summary.json and map.png here (as tandem-sim explore does)",
    )
    parser.add_argument("--result", default=None, help="write the run result (.npz) here")
    parser.add_argument(
        "--stand-in-for",
        default=None,
        metavar="UGV",
        help="stand in for the central coordinator, hosted by this UGV's process, while its "
        "team cannot reach the centre; hand back when the centre is back or standard input "
        "closes (started by tandem-agent --stand-in-after; docs/teams.md; None: this is the "
        "central coordinator)",
    )
    parser.add_argument(
        "--world-id",
        default=None,
        metavar="HEX",
        help="admit agents carrying this world fingerprint (None: --world's)",
    )
    parser.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="FILE",
        help="record the fleet's bus, as this coordinator receives it, to this MCAP file",
    )
    parser.add_argument(
        "--live",
        action="store_true",
        help="serve the Foxglove live view on ws://localhost:8765 (docs/recording.md)",
    )
    add_list_worlds(parser)
    add_version(parser)
    add_bus_arguments(parser, default_mode="router")
    return parser


def _config(args: argparse.Namespace, argv: Sequence[str]) -> CoordinatorConfig:
    """The coordinator's config: the --config file (if any), then every flag given explicitly."""
    parser = build_parser()
    config = config_from_args(
        CoordinatorConfig, args, argv, parser, _CONFIG_FLAGS, epoch=new_epoch()
    )
    if args.config is None or "robot_radius_m" in flags_given(parser, argv):
        exploration = dataclasses.replace(config.exploration, robot_radius_m=args.robot_radius_m)
        config = dataclasses.replace(config, exploration=exploration)
    return config


def _surface(name: str, result: RunResult) -> npt.NDArray[np.bool_] | None:
    """The desk tops to map when ``name`` is a built-in world with desks or a world file
    (coverage.elevated of summary.json); None for a plain map. Imports the simulator's
    worlds only in that case: a plain map YAML needs no simulator code."""
    if is_map_path(name) and not is_world_file(name):
        return None
    from sims.worlds import elevated_world_names, load_elevated_world

    if name not in elevated_world_names() and not is_world_file(name):
        return None
    world = load_elevated_world(name)
    if not world.regions:
        return None
    starts = [r.start_xy for r in result.agents.values() if r.start_xy is not None]
    try:
        return world.reachable_surface(starts)
    except GridMapError as exc:  # a start off the free floor: no elevated coverage to give
        logging.getLogger(PROG).warning("no elevated coverage: %s", exc)
        return None


def _write_outputs(result: RunResult, world: OccupancyMap, args: argparse.Namespace) -> None:
    """summary.json (coverage against the --world map) and map.png under --out."""
    from experiments.plots.explore import draw_map

    summary = build_summary(
        result,
        world,
        world=args.world,
        seed=None,
        allocator=args.allocator,
        surface=_surface(args.world, result),
    )
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    draw_map(result, summary, args.out / "map.png")
    logging.getLogger(PROG).info("wrote %s and %s", args.out / "summary.json", args.out / "map.png")


@contextlib.contextmanager
def _recording(args: argparse.Namespace, bus: Bus, config: CoordinatorConfig) -> Iterator[None]:
    """With --record/--live: the coordinator's own session also feeds a recorder (its
    callbacks only enqueue; a thread writes), so the file and the live view hold what this
    coordinator received and sent."""
    if args.record is None and not args.live:
        yield
        return
    from recording import BusRecorder, Recorder, RecordingError

    try:
        recorder = Recorder(
            args.record,
            live=args.live,
            metadata={"fleet": config.fleet, "world": args.world, "command": PROG},
        )
    except RecordingError as exc:
        raise CliError(str(exc)) from exc
    log = logging.getLogger(PROG)
    if recorder.live_port is not None:
        log.info("live view on ws://localhost:%d", recorder.live_port)
    with recorder, BusRecorder(bus, recorder, fleet=config.fleet):
        yield
    if args.record is not None:
        log.info("recorded the bus to %s", args.record)


def main(argv: Sequence[str] | None = None) -> int:
    """Run one exploration; exit 0 when it completed, 1 when it stopped early, 2 on errors."""
    import sys

    words = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(words)
    configure_logging(default=logging.INFO)
    if not args.listen and args.mode == "router":
        args.listen = [DEFAULT_LISTEN]
    stop = stop_on_signals()
    try:
        if args.out is not None:
            check_out_dir(args.out)
        world = load_occupancy(args.world)
        geometry = world.geometry
        config = _config(args, words)
        world_id = map_fingerprint(world) if args.world_id is None else args.world_id
        config = dataclasses.replace(config, world_id=world_id)
        if config.stand_in_for:
            logging.getLogger(PROG).info(
                "standing in for the central coordinator, hosted by %s: the %s allocator, teams %s",
                config.stand_in_for,
                args.allocator,
                config.teams.mode,
            )
        with Bus(bus_config_from_args(args), stop=stop) as bus, _recording(args, bus, config):
            coordinator = ExplorationCoordinator(
                bus,
                config,
                geometry,
                make_allocator(args.allocator),
                host_gone=_host_pipe() if config.stand_in_for else None,
            )
            result = coordinator.run(stop)
        if args.result:
            save_result(result, args.result)
        if args.out is not None:
            _write_outputs(result, world, args)
        logging.getLogger(PROG).info(
            "run %s after %d iterations",
            "completed" if result.completed else "stopped",
            result.iterations,
        )
    except USER_ERRORS as exc:
        return fail(PROG, exc)
    if stop.by_signal:
        return stop.exit_code
    return 0 if result.completed or config.stand_in_for else 1


def _host_pipe() -> threading.Event:
    """Set when standard input closes: a stand-in's host agent ended, or asks it to."""
    import os
    import sys

    closed = threading.Event()

    def read() -> None:
        with contextlib.suppress(OSError, ValueError):
            while os.read(sys.stdin.fileno(), 4096):
                pass
        closed.set()

    threading.Thread(target=read, name="host-pipe", daemon=True).start()
    return closed


def run() -> NoReturn:
    """The console script: :func:`main`, then a hard exit with its code (see ``exit_process``)."""
    exit_process(main)


if __name__ == "__main__":
    run()
