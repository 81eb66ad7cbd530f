"""What every tandem command shares: one error style, help format, map loading, signals.

User errors (a bad flag value, a missing file, a map that cannot be read, a fleet that did not
start) print ``prog: error: ...`` on stderr and exit 2, with no traceback, as argparse itself
does; Ctrl-C and SIGTERM set a stop event that every waiting loop checks. The shared flags are
in :mod:`cli.flags`.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import NoReturn

from agents.errors import AgentError
from coordinator.errors import CoordinatorError
from gridmap.errors import GridMapError
from gridmap.map_server import load_map
from gridmap.occupancy import OccupancyMap
from protocol.errors import ProtocolError

__all__ = [
    "USER_ERRORS",
    "CliError",
    "HelpFormatter",
    "StopSignal",
    "check_out_dir",
    "configure_logging",
    "exit_process",
    "fail",
    "is_map_path",
    "is_world_file",
    "load_occupancy",
    "new_epoch",
    "stop_on_signals",
]


class CliError(Exception):
    """A command-line value that is well formed but cannot be used (an unwritable folder)."""


#: The root errors of the packages a deployed process uses: what a command reports as a user
#: error (exit 2). Simulation commands add sims' and experiments' roots (``SIM_ERRORS``).
USER_ERRORS: tuple[type[Exception], ...] = (
    CliError,
    ProtocolError,
    GridMapError,
    AgentError,
    CoordinatorError,
)


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Help that shows every flag's default (STYLE.md "CLIs") and keeps examples as written."""


def fail(prog: str, exc: BaseException | str) -> int:
    """Report a user error the argparse way (``prog: error: ...`` on stderr); returns 2."""
    print(f"{prog}: error: {exc}", file=sys.stderr)
    return 2


def exit_process(main: Callable[[], int]) -> NoReturn:
    """Run a command's ``main`` and end the process with its code, skipping interpreter teardown.

    Every command closes its Zenoh sessions before ``main`` returns, but zenoh's own threads can
    still be inside a Python callback at that moment; a normal interpreter shutdown then ends
    them with a forced unwind through Rust frames, which glibc turns into an abort ("FATAL:
    exception not rethrown", exit -6) instead of the command's exit code. So the streams and the
    log are flushed and the process ends with ``os._exit``. Tests call ``main`` directly.
    """
    try:
        code = main()
    except BrokenPipeError:  # the reader went (``tandem-sim explore --list-worlds | head -1``)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 128 + signal.SIGPIPE
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed or broken pipe
            stream.flush()
    os._exit(code)


def configure_logging(verbose: bool = False, *, default: int = logging.WARNING) -> None:
    """Log to stderr: INFO with ``--verbose``, else ``default``."""
    logging.basicConfig(
        level=logging.INFO if verbose else default,
        format="%(asctime)s %(name)s %(message)s",
        stream=sys.stderr,
    )


class StopSignal(threading.Event):
    """A stop event that remembers the signal that set it."""

    def __init__(self) -> None:
        super().__init__()
        self.signum: int | None = None

    @property
    def by_signal(self) -> bool:
        """Whether a signal (not the program itself) set the event."""
        return self.signum is not None

    @property
    def exit_code(self) -> int:
        """The shell's code for death by the signal: 128 + its number (130 SIGINT, 143 SIGTERM)."""
        return 128 + (self.signum or 0)

    @property
    def name(self) -> str:
        """The signal's name, e.g. ``SIGINT`` (empty when no signal arrived)."""
        return signal.Signals(self.signum).name if self.signum else ""


def stop_on_signals() -> StopSignal:
    """An event set by SIGINT or SIGTERM (the first one; a second SIGINT interrupts at once)."""
    stop = StopSignal()

    def handler(signum: int, frame: FrameType | None) -> None:
        if stop.is_set() and signum == signal.SIGINT:
            raise KeyboardInterrupt
        stop.signum = signum
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stop


def new_epoch() -> int:
    """A process identity, not simulation logic: a restarted process is a new epoch (µs)."""
    return time.time_ns() // 1000


def is_map_path(name_or_yaml: str) -> bool:
    """Whether ``--world`` names a map YAML file rather than a built-in world."""
    return name_or_yaml.endswith((".yaml", ".yml")) or Path(name_or_yaml).is_file()


def load_occupancy(name_or_yaml: str) -> OccupancyMap:
    """A map YAML through gridmap alone, or a built-in world (which imports the simulator)."""
    if is_map_path(name_or_yaml) and not is_world_file(name_or_yaml):
        return load_map(name_or_yaml)
    from sims.worlds import load_world  # a built-in world or a world file: the UGVs' floor

    return load_world(name_or_yaml)


def is_world_file(path: str) -> bool:
    """Whether ``path`` is a world file (a map plus elevated regions: docs/worlds.md) rather
    than a map_server YAML, told by its ``elevated`` key without importing the simulator."""
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return False  # the map reader gives the specific error
    return isinstance(data, dict) and "elevated" in data and "image" not in data


def check_out_dir(path: Path, flag: str = "--out") -> None:
    """Fail now, not after a long run, if results cannot be written under ``path``.

    Raises:
        CliError: ``path`` is an existing file, or the folder cannot be created or written.
    """
    if path.exists() and not path.is_dir():
        raise CliError(f"{flag} {path} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".tandem-write-check"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise CliError(f"cannot write results under {flag} {path}: {exc.strerror}") from exc
