"""What the bus-client commands (``tandem-record``, ``tandem-replay``) parse alike."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from typing import Final

from cli.common import configure_logging
from cli.flags import add_version

__all__ = ["DEFAULT_CONNECT", "finish_parser", "parse_client_args"]

#: Where a client command connects without ``-e``: a router on this machine.
DEFAULT_CONNECT: Final = "tcp/127.0.0.1:7447"


def finish_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add ``-v/--verbose`` and ``--version``, the last flags of every client command."""
    parser.add_argument("-v", "--verbose", action="store_true", help="log at INFO")
    add_version(parser)
    return parser


def parse_client_args(
    parser: argparse.ArgumentParser, argv: Sequence[str] | None
) -> argparse.Namespace:
    """Parse ``argv`` (the process's if None), configure logging, default ``-e``."""
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    configure_logging(args.verbose, default=logging.WARNING)
    if not args.connect and args.mode == "client":
        args.connect = [DEFAULT_CONNECT]
    return args
