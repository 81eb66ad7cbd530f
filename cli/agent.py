"""``tandem-agent``: one vehicle as one process.

Example::

    tandem-agent --id ugv1 --kind ugv --world room_with_corner --start 1.0,2.5 \\
        -e tcp/127.0.0.1:7447

This module is a composition root: ``--backend sim`` wires the simulated vehicle and laser
from ``sims`` and the grid planner from ``coordinator`` into an agent.
"""

from __future__ import annotations

import argparse
import logging
import math
import signal
import threading
import time
from collections.abc import Sequence

from agents.base import AgentConfig
from agents.errors import AgentError
from agents.explorer import ExplorerAgent
from gridmap.errors import GridMapError
from protocol.bus import Bus, add_bus_arguments, bus_config_from_args
from protocol.errors import ProtocolError

DEFAULT_CONNECT = "tcp/127.0.0.1:7447"
#: An agent's link lease: a hung or cut-off vehicle is dropped after this (DESIGN.md "Presence").
DEFAULT_LEASE_S = 2.0


def parse_xy(text: str) -> tuple[float, float]:
    """Parse ``X,Y`` in metres."""
    try:
        x_text, y_text = text.split(",")
        x, y = float(x_text), float(y_text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected X,Y in metres, got {text!r}") from exc
    if not (math.isfinite(x) and math.isfinite(y)):
        raise argparse.ArgumentTypeError(f"X,Y must be finite numbers, got {text!r}")
    return x, y


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``tandem-agent``."""
    parser = argparse.ArgumentParser(prog="tandem-agent", description="Run one vehicle.")
    parser.add_argument("--id", required=True, help="agent id, one key chunk (e.g. ugv1)")
    parser.add_argument("--kind", choices=("ugv", "mav"), default="ugv")
    parser.add_argument("--fleet", default="default")
    parser.add_argument("--backend", choices=("sim",), default="sim")
    parser.add_argument("--world", default=None, help="built-in world name or map YAML")
    parser.add_argument("--start", type=parse_xy, required=True, help="X,Y in metres")
    parser.add_argument("--speed-mps", type=float, default=0.5)
    parser.add_argument("--robot-radius-m", type=float, default=0.2)
    parser.add_argument("--laser-range-m", type=float, default=8.0)
    parser.add_argument("--laser-resolution-deg", type=float, default=1.0)
    parser.add_argument("--horizon-m", type=float, default=5.0)
    parser.add_argument("--sense-step-m", type=float, default=0.5)
    add_bus_arguments(parser, default_mode="client")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one agent until the coordinator ends the run or SIGINT/SIGTERM."""
    from gridmap.planning import GridPathPlanner
    from sims.errors import SimError
    from sims.laser import LaserConfig
    from sims.vehicle import SimLaser, SimVehicle
    from sims.worlds import DEFAULT_WORLD, load_world

    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    if not args.connect and args.mode == "client":
        args.connect = [DEFAULT_CONNECT]
    if args.lease_s is None:
        args.lease_s = DEFAULT_LEASE_S
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        truth = load_world(args.world or DEFAULT_WORLD)
        x_m, y_m = args.start
        if not truth.is_free(x_m, y_m):
            parser.error(f"--start {x_m},{y_m} is not on a free cell of the world")
        config = AgentConfig(
            agent_id=args.id,
            kind=args.kind,
            fleet=args.fleet,
            horizon_m=args.horizon_m,
            sense_step_m=args.sense_step_m,
            epoch=time.time_ns() // 1000,  # a process identity, not simulation logic
        )
        vehicle = SimVehicle(
            x_m=x_m, y_m=y_m, speed_mps=args.speed_mps, step_m=truth.geometry.resolution_m
        )
        sensor = SimLaser(
            truth,
            LaserConfig(
                range_m=args.laser_range_m,
                angular_resolution_rad=math.radians(args.laser_resolution_deg),
            ),
        )
        with Bus(bus_config_from_args(args)) as bus:
            agent = ExplorerAgent(
                bus,
                config,
                vehicle=vehicle,
                sensor=sensor,
                planner=GridPathPlanner(args.robot_radius_m),
            )
            agent.run(stop)
    except (ProtocolError, AgentError, SimError, GridMapError) as exc:
        parser.exit(2, f"tandem-agent: {exc}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
