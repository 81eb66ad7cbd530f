"""``tandem-coordinator``: the exploration coordinator as one process (router by default).

Example::

    tandem-coordinator --world room_with_corner --expect 3 -l tcp/0.0.0.0:7447

A composition root: ``--world`` reads the map geometry through ``sims``.
"""

from __future__ import annotations

import argparse
import logging
import signal
import threading
import time
from collections.abc import Sequence

from coordinator.allocation import ALLOCATORS, make_allocator
from coordinator.errors import CoordinatorError
from coordinator.exploration import ExplorationConfig
from coordinator.services.exploration import CoordinatorConfig, ExplorationCoordinator
from coordinator.services.result_io import save_result
from gridmap.errors import GridMapError
from protocol.bus import Bus, add_bus_arguments, bus_config_from_args
from protocol.errors import ProtocolError

DEFAULT_LISTEN = "tcp/0.0.0.0:7447"


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``tandem-coordinator``."""
    parser = argparse.ArgumentParser(prog="tandem-coordinator", description=__doc__)
    parser.add_argument("--fleet", default="default")
    parser.add_argument("--world", default=None, help="built-in world name or map YAML")
    parser.add_argument("--expect", type=int, default=1, help="agents to wait for")
    parser.add_argument("--allocator", choices=sorted(ALLOCATORS), default="nearest")
    parser.add_argument("--max-iterations", type=int, default=1000)
    parser.add_argument("--robot-radius-m", type=float, default=0.2)
    parser.add_argument("--join-timeout-s", type=float, default=60.0)
    parser.add_argument("--report-timeout-s", type=float, default=30.0)
    parser.add_argument("--result", default=None, help="write the run result (.npz) here")
    add_bus_arguments(parser, default_mode="router")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one exploration; exit 0 when it completed, 1 when it stopped early."""
    from sims.worlds import DEFAULT_WORLD, load_world

    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    if not args.listen and args.mode == "router":
        args.listen = [DEFAULT_LISTEN]
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        geometry = load_world(args.world or DEFAULT_WORLD).geometry
        config = CoordinatorConfig(
            fleet=args.fleet,
            expected_agents=args.expect,
            max_iterations=args.max_iterations,
            join_timeout_s=args.join_timeout_s,
            report_timeout_s=args.report_timeout_s,
            exploration=ExplorationConfig(robot_radius_m=args.robot_radius_m),
            epoch=time.time_ns() // 1000,  # a process identity, not simulation logic
        )
        with Bus(bus_config_from_args(args)) as bus:
            coordinator = ExplorationCoordinator(
                bus, config, geometry, make_allocator(args.allocator)
            )
            result = coordinator.run(stop)
        if args.result:
            save_result(result, args.result)
        logging.getLogger("tandem-coordinator").info(
            "run %s after %d iterations",
            "completed" if result.completed else "stopped",
            result.iterations,
        )
    except (ProtocolError, CoordinatorError, GridMapError) as exc:
        parser.exit(2, f"tandem-coordinator: {exc}\n")
    return 0 if result.completed else 1


if __name__ == "__main__":
    raise SystemExit(main())
