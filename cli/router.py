"""``tandem-router``: a standalone Zenoh router that keeps vehicles talking to each other
while a coordinator restarts (DESIGN.md "Bus")."""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
from collections.abc import Sequence
from typing import NoReturn

from cli.common import (
    USER_ERRORS,
    HelpFormatter,
    configure_logging,
    exit_process,
    fail,
    stop_on_signals,
)
from cli.flags import (
    add_bus_arguments,
    add_config_file,
    add_version,
    bus_config_from_args,
    flags_given,
)
from protocol.bus import Bus
from protocol.bus_config import BusConfig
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
    add_config_file(parser, "BusConfig")
    add_version(parser)
    return parser


#: Zenoh flags and the BusConfig fields they set.
_BUS_FLAGS = {
    "mode": "mode",
    "connect": "connect",
    "listen": "listen",
    "zenoh_config": "config_file",
    "lease_s": "lease_s",
    "multicast_scouting": "multicast_scouting",
}


def _bus_config(args: argparse.Namespace, argv: Sequence[str]) -> BusConfig:
    """The flags' BusConfig, or the --config file's with the flags given on top."""
    from_flags = bus_config_from_args(args)
    if args.config is None:
        return from_flags
    given = flags_given(build_parser(), argv)
    changes = {f: getattr(from_flags, f) for d, f in _BUS_FLAGS.items() if d in given}
    return dataclasses.replace(BusConfig.from_file(args.config), **changes)


def main(argv: Sequence[str] | None = None) -> int:
    """Run a router until SIGINT or SIGTERM."""
    words = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(words)
    configure_logging(default=logging.INFO)
    if not args.listen and args.mode == "router":
        args.listen = [DEFAULT_LISTEN]
    stop = stop_on_signals()
    try:
        with Bus(_bus_config(args, words), stop=stop) as bus:
            bus.declare_token(alive_key(args.fleet, "router", args.id, bus.zid))
            where = ", ".join(args.listen) if args.listen else ", ".join(args.connect)
            logging.getLogger(PROG).info("%s session up (%s)", args.mode, where or "no endpoint")
            stop.wait()
    except ConnectInterruptedError:
        pass  # stopped while waiting for a router: the signal's exit code below
    except USER_ERRORS as exc:
        return fail(PROG, exc)
    return stop.exit_code


def run() -> NoReturn:
    """The console script: :func:`main`, then a hard exit with its code (see ``exit_process``)."""
    exit_process(main)


if __name__ == "__main__":
    run()
