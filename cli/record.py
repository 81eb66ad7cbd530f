"""``tandem-record``: record a fleet's bus to MCAP (and show it live in Foxglove).

Also the in-process recording behind ``tandem-sim explore --record FILE --live``
(:func:`explore_recorded`).
"""

from __future__ import annotations

import argparse
import logging
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from cli.client_command import finish_parser, parse_client_args
from cli.common import USER_ERRORS, CliError, HelpFormatter, exit_process, fail, stop_on_signals
from cli.flags import add_bus_arguments, bus_config_from_args
from coordinator.services.exploration import IterationInfo
from coordinator.services.summary import FloorCoverage
from protocol.bus import Bus
from protocol.errors import ConnectInterruptedError
from recording import (
    ANY_FLEET,
    DEFAULT_LIVE_PORT,
    BusRecorder,
    Recorder,
    RecordingError,
    run_recorder,
)
from sims.explore import ExploreRun, Progress, scenario_truth
from sims.fleet import run_in_process
from sims.scenario import ExploreScenario
from sims.starts import resolve_starts

__all__ = [
    "add_record_arguments",
    "build_parser",
    "explore_recorded",
    "main",
    "open_recorder",
    "run",
]

DESCRIPTION = """\
Record every message a fleet publishes on the bus into an MCAP file (key as topic, receive
time, msgpack payload), with the merged map, vehicle poses, paths, assignments, frontiers
and routes as Foxglove channels. --live also serves them to Foxglove over a WebSocket
(open ws://localhost:8765 in the Foxglove app). Stop with Ctrl-C; the file is complete then.

example:
  tandem-record --out run.mcap --fleet default -e tcp/127.0.0.1:7447 --live"""
#: What this command reports as a user error (exit 2).
ERRORS: tuple[type[Exception], ...] = (*USER_ERRORS, RecordingError)
PROG = "tandem-record"
log = logging.getLogger(PROG)


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``tandem-record``."""
    parser = argparse.ArgumentParser(
        prog=PROG, description=DESCRIPTION, formatter_class=HelpFormatter
    )
    add_bus_arguments(parser, default_mode="client")
    parser.add_argument("--out", type=Path, default=None, help="the MCAP file to write")
    parser.add_argument(
        "--fleet", default="default", help=f"fleet to record (one key chunk; {ANY_FLEET!r}: all)"
    )
    parser.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    parser.add_argument("--live", action="store_true", help="serve the Foxglove live view")
    parser.add_argument(
        "--live-port", type=int, default=DEFAULT_LIVE_PORT, help="port of the live view"
    )
    parser.add_argument(
        "--duration-s", type=float, default=None, help="stop after this many seconds"
    )
    return finish_parser(parser)


def main(argv: Sequence[str] | None = None) -> int:
    """Record until SIGINT, SIGTERM or ``--duration-s``."""
    parser = build_parser()
    args = parse_client_args(parser, argv)
    if args.out is None and not args.live:
        parser.error("give --out FILE, --live, or both")
    if args.duration_s is not None and not args.duration_s > 0:
        parser.error(f"--duration-s must be > 0, got {args.duration_s}")
    stop = stop_on_signals()
    timer = None
    try:
        config = bus_config_from_args(args)
        with Recorder(
            args.out,
            live=args.live,
            port=args.live_port,
            overwrite=args.overwrite,
            metadata={"fleet": args.fleet, "command": "tandem-record"},
        ) as recorder:
            if recorder.live_port is not None:
                print(f"{PROG}: live view on ws://localhost:{recorder.live_port}", file=sys.stderr)
            if args.duration_s is not None:
                timer = threading.Timer(args.duration_s, stop.set)
                timer.daemon = True
                timer.start()
            try:
                count = run_recorder(config, recorder, stop, fleet=args.fleet)
            except ConnectInterruptedError:
                count = 0  # stopped while waiting for a router: an empty, valid file
        where = f" to {args.out}" if args.out is not None else ""
        print(f"{PROG}: recorded {count} bus messages on {len(recorder.counts)} keys{where}")
    except ERRORS as exc:
        return fail(PROG, exc)
    finally:
        if timer is not None:
            timer.cancel()
    return stop.exit_code if stop.by_signal else 0


def add_record_arguments(parser: argparse.ArgumentParser) -> None:
    """``--record FILE`` and ``--live`` of the ``tandem-sim`` commands that run in-process."""
    parser.add_argument(
        "--record", type=Path, default=None, metavar="FILE", help="record the run to this MCAP file"
    )
    parser.add_argument(
        "--live", action="store_true", help="serve the Foxglove live view on ws://localhost:8765"
    )


def open_recorder(
    record: Path | None,
    *,
    live: bool,
    live_port: int = DEFAULT_LIVE_PORT,
    metadata: dict[str, str],
    prog: str = "tandem-sim",
) -> Recorder:
    """A :class:`Recorder` for an in-process run; says where the live view is.

    Raises:
        CliError: the file exists or cannot be written, or the live port is taken.
    """
    try:
        recorder = Recorder(record, live=live, port=live_port, metadata=metadata)
    except RecordingError as exc:
        raise CliError(str(exc)) from exc
    if recorder.live_port is not None:
        print(f"{prog}: live view on ws://localhost:{recorder.live_port}", file=sys.stderr)
    return recorder


def explore_recorded(
    scenario: ExploreScenario,
    *,
    record: Path | None,
    live: bool,
    live_port: int = DEFAULT_LIVE_PORT,
    progress: Progress | None = None,
    stop: threading.Event | None = None,
) -> ExploreRun:
    """``sims.explore.explore`` in one process, with the fleet's bus recorded and/or live.

    The recorder subscribes on the fleet's router session itself (``run_in_process``'s
    ``watch``), before the coordinator and the vehicles start: it sees every message from
    the first, with no session or connection of its own.

    Raises:
        CliError: the recording cannot start (the file exists, the port is taken) or
            failed on the way.
        SimError: as ``explore``.
    """
    truth, surface = scenario_truth(scenario)
    recorder = open_recorder(
        record,
        live=live,
        live_port=live_port,
        metadata={"fleet": scenario.fleet, "world": scenario.world, "command": "tandem-sim"},
    )
    feeds: list[BusRecorder] = []

    def watch(bus: Bus) -> BusRecorder:
        feeds.append(BusRecorder(bus, recorder, fleet=scenario.fleet))
        return feeds[-1]

    on_iteration: Callable[[IterationInfo], None] | None = None
    if progress is not None:
        meter = FloorCoverage(truth, resolve_starts(scenario, truth))
        report = progress

        def on_iteration(info: IterationInfo) -> None:
            if info.cells is not None:
                report(meter.of(info.cells), info.iteration + 1)

    with recorder:
        result = run_in_process(scenario, progress=on_iteration, stop=stop, watch=watch)
    failure = next((f.failure for f in feeds if f.failure is not None), None)
    if failure is not None:
        raise CliError(f"the recording failed: {failure}") from failure
    return ExploreRun(scenario=scenario, result=result, truth=truth, surface=surface)


def run() -> NoReturn:
    """The console script: :func:`main`, then a hard exit with its code (see ``exit_process``)."""
    exit_process(main)


if __name__ == "__main__":
    run()
