"""``tandem-router``: a standalone Zenoh router that keeps vehicles talking to each other
while a coordinator restarts (DESIGN.md "Bus")."""

from __future__ import annotations

import argparse
import logging
from collections.abc import Sequence

from cli.common import (
    USER_ERRORS,
    HelpFormatter,
    add_version,
    configure_logging,
    fail,
    stop_on_signals,
)
from protocol.bus import Bus, add_bus_arguments, bus_config_from_args
from protocol.errors import ConnectInterruptedError
from protocol.keys import alive_key

DESCRIPTION = """\
Run a standalone Zenoh router for a fleet: vehicles keep talking to each other through it
while a coordinator restarts.

example:
  tandem-router -l tcp/0.0.0.0:7447"""
DEFAULT_LISTEN = "tcp/0.0.0.0:7447"
PROG = "tandem-router"


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``tandem-router``."""
    parser = argparse.ArgumentParser(
        prog=PROG, description=DESCRIPTION, formatter_class=HelpFormatter
    )
    add_bus_arguments(parser, default_mode="router")
    parser.add_argument("--fleet", default="default", help="fleet name (one key chunk)")
    parser.add_argument("--id", default="router", help="name of this router's liveliness token")
    add_version(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run a router until SIGINT or SIGTERM."""
    args = build_parser().parse_args(argv)
    configure_logging(default=logging.INFO)
    if not args.listen and args.mode == "router":
        args.listen = [DEFAULT_LISTEN]
    stop = stop_on_signals()
    try:
        with Bus(bus_config_from_args(args), stop=stop) as bus:
            bus.declare_token(alive_key(args.fleet, "router", args.id, bus.zid))
            where = ", ".join(args.listen) if args.listen else ", ".join(args.connect)
            logging.getLogger(PROG).info("%s session up (%s)", args.mode, where or "no endpoint")
            stop.wait()
    except ConnectInterruptedError:
        pass  # stopped while waiting for a router: the signal's exit code below
    except USER_ERRORS as exc:
        return fail(PROG, exc)
    return stop.exit_code


if __name__ == "__main__":
    raise SystemExit(main())
