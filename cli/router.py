"""``tandem-router``: a standalone Zenoh router that keeps vehicles talking to each other
while a coordinator restarts (DESIGN.md "Bus")."""

from __future__ import annotations

import argparse
import logging
import signal
import threading
from collections.abc import Sequence

from protocol.bus import Bus, add_bus_arguments, bus_config_from_args
from protocol.errors import ProtocolError
from protocol.keys import alive_key

DEFAULT_LISTEN = "tcp/0.0.0.0:7447"


def main(argv: Sequence[str] | None = None) -> int:
    """Run a router until SIGINT or SIGTERM."""
    parser = argparse.ArgumentParser(prog="tandem-router", description=__doc__)
    add_bus_arguments(parser, default_mode="router")
    parser.add_argument("--fleet", default="default")
    parser.add_argument("--id", default="router", help="name of this router's liveliness token")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    if not args.listen:
        args.listen = [DEFAULT_LISTEN]
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        with Bus(bus_config_from_args(args)) as bus:
            bus.declare_token(alive_key(args.fleet, "router", args.id, bus.zid))
            logging.getLogger("tandem-router").info("listening on %s", ", ".join(args.listen))
            stop.wait()
    except ProtocolError as exc:
        parser.exit(2, f"tandem-router: {exc}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
