"""``tandem-agent``: one vehicle as one process."""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from agents.base import AgentConfig, AgentStats
from agents.stand_in import StandInHost
from cli.common import (
    USER_ERRORS,
    HelpFormatter,
    check_out_dir,
    configure_logging,
    exit_process,
    fail,
    new_epoch,
    stop_on_signals,
)
from cli.flags import (
    add_bus_arguments,
    add_config_file,
    add_list_worlds,
    add_vehicle_arguments,
    add_version,
    attach_negative_values,
    bus_config_from_args,
    config_from_args,
    parse_xy,
)
from gridmap.fingerprint import map_fingerprint
from protocol.bus import Bus
from protocol.errors import ConnectInterruptedError

PROG = "tandem-agent"
DESCRIPTION = """\
Run one vehicle of a fleet: it joins the coordinator, follows its assignments, maps with its
sensors and shares what it maps. With --backend sim the vehicle and its sensors are
simulated in --world: a UGV (--kind ugv) drives the floor and maps it with a laser (desks
block it); a MAV (--kind mav) flies at --altitude-m above the desks and maps the elevated
layer with a down-facing depth sensor and a sonar.

--world takes a built-in world name (floor-only or with desks), a map_server YAML or a
world file (docs/worlds.md); --furnish N adds N desks to it, placed by --seed, so every
process given the same --world, --furnish and --seed runs in the same world.

examples:
  tandem-agent --id ugv1 --world room_with_corner --start=-1.5,2.0 -e tcp/127.0.0.1:7447
  tandem-agent --id mav1 --kind mav --world office_desks --start=-1.5,2.0 --robot-radius-m 0.15"""
EPILOG = """\
exit codes:
  0    the coordinator ended the run: it completed, or was stopped on purpose (a signal to
       the coordinator, --max-iterations, goals no allotment can take)
  1    the coordinator said the run failed (agents that did not join, or never came back)
  2    a usage error, a refusal by the coordinator (another world, the id taken), or no
       coordinator within its timeout
  130  stopped by SIGINT (Ctrl-C)
  143  stopped by SIGTERM"""
#: The exit code of an agent whose coordinator said the run failed.
EXIT_RUN_FAILED = 1
DEFAULT_CONNECT = "tcp/127.0.0.1:7447"
DEFAULT_WORLD = "room_with_corner"
#: An agent's link lease: a hung or cut-off vehicle is dropped after this (DESIGN.md "Presence").
DEFAULT_LEASE_S = 2.0
#: How long a UGV waits for an unreachable central coordinator before its team plans alone.
DEFAULT_STAND_IN_S = 10.0
_DEFAULTS = AgentConfig(agent_id="a")
#: Flags that set AgentConfig fields (``--config`` gives the rest).
_CONFIG_FLAGS = {
    "id": "agent_id",
    "kind": "kind",
    "fleet": "fleet",
    "horizon_m": "horizon_m",
    "sense_step_m": "sense_step_m",
}


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``tandem-agent``."""
    from sims.furnish import FurnishConfig
    from sims.simulated import SimVehicleSpec
    from sims.worlds import elevated_world_names

    sim = SimVehicleSpec()
    furnish = FurnishConfig()
    parser = argparse.ArgumentParser(
        prog=PROG, description=DESCRIPTION, epilog=EPILOG, formatter_class=HelpFormatter
    )
    parser.add_argument("--id", required=True, help="agent id, one key chunk (e.g. ugv1)")
    parser.add_argument(
        "--kind", choices=("ugv", "mav"), default=_DEFAULTS.kind, help="what vehicle it is"
    )
    parser.add_argument("--fleet", default=_DEFAULTS.fleet, help="fleet name (one key chunk)")
    parser.add_argument(
        "--backend", choices=("sim",), default="sim", help="vehicle and sensor backend"
    )
    parser.add_argument(
        "--world",
        default=DEFAULT_WORLD,
        help=f"built-in world (with desks: {', '.join(elevated_world_names())}; floor-only: "
        "--list-worlds), map_server YAML or world file",
    )
    parser.add_argument(
        "--furnish",
        type=int,
        default=0,
        metavar="N",
        help="place N more desks in the world's free floor (with --seed)",
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="seed of the --furnish desks' places and sizes"
    )
    parser.add_argument(
        "--furnish-radius-m",
        type=float,
        default=furnish.ugv_radius_m,
        help="UGV radius the --furnish desks keep corridors open for",
    )
    parser.add_argument(
        "--start", type=parse_xy, required=True, help="start X,Y in metres (map frame)"
    )
    add_vehicle_arguments(
        parser,
        vehicle="the vehicle's",
        robot_radius_m=sim.robot_radius_m,
        speed_mps=sim.speed_mps,
        laser_range_m=sim.laser_range_m,
        horizon_m=_DEFAULTS.horizon_m,
    )
    parser.add_argument(
        "--altitude-m",
        type=float,
        default=sim.altitude_m,
        help="a MAV's flying height above the floor (above every desk of the world)",
    )
    parser.add_argument(
        "--laser-resolution-deg",
        type=float,
        default=sim.laser_resolution_deg,
        help="angle between a UGV's laser rays in degrees",
    )
    parser.add_argument(
        "--sense-step-m",
        type=float,
        default=_DEFAULTS.sense_step_m,
        help="distance between two scans while driving",
    )
    parser.add_argument(
        "--stand-in-after",
        type=float,
        default=DEFAULT_STAND_IN_S,
        metavar="S",
        help="a UGV: when the central coordinator has been out of reach this long and this "
        "UGV has the lowest id its team reaches, host a stand-in coordinator for the team "
        "until the centre is back (0: never; docs/teams.md)",
    )
    parser.add_argument(
        "--stand-in-out",
        type=Path,
        default=None,
        metavar="DIR",
        help="a UGV hosting stand-ins: each writes its summary.json, map.png and run result "
        "under DIR/stand-in-N (N counts this agent's stand-ins), so what the team mapped "
        "without the centre is kept even if the centre never comes back (None: not written)",
    )
    add_config_file(parser, "AgentConfig")
    add_list_worlds(parser)
    add_version(parser)
    add_bus_arguments(parser, default_mode="client")
    return parser


def _config(args: argparse.Namespace, argv: Sequence[str]) -> AgentConfig:
    """The agent's config: the --config file (if any), then every flag given explicitly."""
    return config_from_args(
        AgentConfig,
        args,
        argv,
        build_parser(),
        _CONFIG_FLAGS,
        file_defaults={"agent_id": args.id},
        epoch=new_epoch(),
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run one agent until the coordinator ends the run or SIGINT/SIGTERM."""
    from sims.errors import SimError
    from sims.run_world import build_world
    from sims.simulated import (
        SimVehicleSpec,
        check_mav_altitude,
        simulated_explorer,
        simulated_mav,
    )

    user_errors: tuple[type[Exception], ...] = (*USER_ERRORS, SimError)
    words = attach_negative_values(sys.argv[1:] if argv is None else argv, ("--start",))
    args = build_parser().parse_args(words)
    configure_logging(default=logging.INFO)
    if not args.connect and args.mode == "client":
        args.connect = [DEFAULT_CONNECT]
    if args.lease_s is None:
        args.lease_s = DEFAULT_LEASE_S
    stop = stop_on_signals()
    try:
        config = _config(args, words)
        if args.furnish < 0:
            return fail(PROG, f"--furnish must be >= 0 (desks to place), got {args.furnish}")
        if args.seed < 0:
            return fail(PROG, f"--seed must be >= 0, got {args.seed}")
        if not (math.isfinite(args.stand_in_after) and args.stand_in_after >= 0):
            return fail(PROG, f"--stand-in-after must be >= 0 s, got {args.stand_in_after}")
        if args.stand_in_out is not None:
            check_out_dir(args.stand_in_out, "--stand-in-out")
        world = build_world(
            args.world,
            furnish_n=args.furnish,
            seed=args.seed,
            ugv_radius_m=args.furnish_radius_m,
        )
        truth = world.ugv_occupancy()
        # Both kinds hand the coordinator the fingerprint of the UGVs' floor, the map it loads.
        config = dataclasses.replace(config, world_id=map_fingerprint(truth))
        spec = SimVehicleSpec(
            speed_mps=args.speed_mps,
            robot_radius_m=args.robot_radius_m,
            laser_range_m=args.laser_range_m,
            laser_resolution_deg=args.laser_resolution_deg,
            altitude_m=args.altitude_m,
        )
        x_m, y_m = args.start
        if config.kind == "mav":
            check_mav_altitude(world, spec.altitude_m)  # before the bus, which may wait
            if not world.floor.is_free(x_m, y_m):
                return fail(PROG, f"--start {x_m},{y_m} is not above a free cell of the world")
        elif not truth.is_free(x_m, y_m):
            return fail(PROG, f"--start {x_m},{y_m} is not on a free cell of the world")
        with Bus(bus_config_from_args(args), stop=stop) as bus:
            if config.kind == "mav":
                stats = simulated_mav(bus, config, world, args.start, spec).run(stop)
            else:
                host = _stand_in_host(args, config)
                agent = simulated_explorer(bus, config, truth, args.start, spec)
                stats = agent.run(stop, host=host)
        logging.getLogger(PROG).info(
            "%s: %s after %d iterations%s, %.1f m driven, %d map deltas sent",
            config.agent_id,
            f"stopped by {stop.name}" if stop.by_signal else "the coordinator ended the run",
            stats.iterations,
            "" if stop.by_signal else _ended(stats),
            stats.distance_m,
            stats.deltas_sent,
        )
        if not stop.by_signal and stats.run_outcome == "failed":
            return EXIT_RUN_FAILED
    except ConnectInterruptedError:
        pass  # stopped while waiting for the coordinator: the signal's exit code below
    except user_errors as exc:
        return fail(PROG, exc)
    return stop.exit_code if stop.by_signal else 0


def _stand_in_host(args: argparse.Namespace, config: AgentConfig) -> StandInHost | None:
    """This UGV's stand-in host (None with --stand-in-after 0): the stand-in coordinator
    plans on --world, admits what this agent's fingerprint admits, and reaches the bus as
    this agent does (a client of the same endpoints)."""
    if args.stand_in_after == 0:
        return None
    command = [
        sys.executable,
        "-m",
        "cli.coordinator",
        "--stand-in-for",
        config.agent_id,
        "--fleet",
        config.fleet,
        "--world",
        args.world,
        "--world-id",
        config.world_id,
        "--robot-radius-m",
        repr(args.robot_radius_m),
        "-m",
        "client" if args.mode == "router" else args.mode,
    ]
    for endpoint in args.connect or []:
        command += ["-e", endpoint]
    if args.lease_s is not None:
        command += ["--lease-s", repr(args.lease_s)]
    if args.multicast_scouting:
        command.append("--multicast-scouting")
    return StandInHost(
        config.agent_id,
        fleet=config.fleet,
        after_s=args.stand_in_after,
        command=command,
        out_dir=args.stand_in_out,
        clock=time.monotonic,
    )


def _ended(stats: AgentStats) -> str:
    """How the coordinator said the run ended: `` (failed: why)`` ('' if it did not say)."""
    if not stats.run_outcome:
        return ""
    why = f": {stats.run_reason}" if stats.run_reason else ""
    return f" ({stats.run_outcome}{why})"


def run() -> NoReturn:
    """The console script: :func:`main`, then a hard exit with its code (see ``exit_process``)."""
    exit_process(main)


if __name__ == "__main__":
    run()
