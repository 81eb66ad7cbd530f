"""The console scripts' entry points: a signal while a command is still starting ends it quietly.

A command imports numpy, scipy, zenoh, the solvers and matplotlib before its ``main`` runs;
on a loaded machine that takes seconds. Ctrl-C or SIGTERM in that window used to print a
``KeyboardInterrupt`` traceback from deep inside some import. Here the command's module is
imported under handlers that end the process at once with the signal's exit code (nothing
has been started or written yet), then Python's own handlers come back and the command's
``run`` installs what it needs.
"""

from __future__ import annotations

import importlib
import os
import signal
from types import FrameType
from typing import NoReturn

__all__ = ["agent", "coordinator", "record", "replay", "router", "sim"]


def _start(prog: str, module: str) -> NoReturn:
    """Import ``module`` with quiet signal handlers, then call its ``run()``."""

    def starting(signum: int, frame: FrameType | None) -> None:
        name = signal.Signals(signum).name
        os.write(2, f"{prog}: stopped by {name} while starting\n".encode())
        os._exit(128 + signum)

    signal.signal(signal.SIGINT, starting)
    signal.signal(signal.SIGTERM, starting)
    command = importlib.import_module(module)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    command.run()
    raise SystemExit(0)  # run() ends the process itself; this line is never reached


def sim() -> NoReturn:
    """``tandem-sim``."""
    _start("tandem-sim", "cli.sim")


def agent() -> NoReturn:
    """``tandem-agent``."""
    _start("tandem-agent", "cli.agent")


def coordinator() -> NoReturn:
    """``tandem-coordinator``."""
    _start("tandem-coordinator", "cli.coordinator")


def router() -> NoReturn:
    """``tandem-router``."""
    _start("tandem-router", "cli.router")


def record() -> NoReturn:
    """``tandem-record``."""
    _start("tandem-record", "cli.record")


def replay() -> NoReturn:
    """``tandem-replay``."""
    _start("tandem-replay", "cli.replay")
