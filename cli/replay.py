"""``tandem-replay``: republish a recorded run's bus messages onto a fleet's keys."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import NoReturn

from cli.client_command import finish_parser, parse_client_args
from cli.common import USER_ERRORS, HelpFormatter, exit_process, fail, stop_on_signals
from cli.flags import add_bus_arguments, bus_config_from_args
from protocol.bus import Bus
from protocol.errors import ConnectInterruptedError
from recording import (
    RecordingError,
    StandIns,
    check_speed,
    read_recording,
    recording_summary,
    replay,
)

__all__ = ["build_parser", "main", "run"]

DESCRIPTION = """\
Republish the bus messages of a tandem-record (or tandem-sim --record) MCAP file on their
keys, in order, at the recorded pace divided by --speed (inf: as fast as possible), so a
coordinator can be re-run on what the vehicles sent. The whole file is checked first: a
truncated or corrupt file is refused and nothing is published. --info prints what the
recording holds (counts, agents, distances, map size) and publishes nothing.

--as-agents re-runs a coordinator on the mission: start `tandem-coordinator --fleet replay`
first, then replay with --as-agents --fleet replay; the coordinator admits the recorded
agents and fuses what they sent.

example:
  tandem-replay run.mcap --speed 4 --fleet replay -e tcp/127.0.0.1:7447"""
#: What this command reports as a user error (exit 2).
ERRORS: tuple[type[Exception], ...] = (*USER_ERRORS, RecordingError)
PROG = "tandem-replay"


def _speed(text: str) -> float:
    try:
        return check_speed(float(text))
    except (ValueError, RecordingError) as exc:
        raise argparse.ArgumentTypeError(f"expected a number > 0 or inf, got {text!r}") from exc


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``tandem-replay``."""
    parser = argparse.ArgumentParser(
        prog=PROG, description=DESCRIPTION, formatter_class=HelpFormatter
    )
    parser.add_argument("recording", help="the MCAP file to replay")
    add_bus_arguments(parser, default_mode="client")
    parser.add_argument(
        "--speed",
        type=_speed,
        default=1.0,
        help="pace factor over the recorded time (inf: no wait)",
    )
    parser.add_argument(
        "--fleet", default=None, help="publish on this fleet's keys instead of the recorded one"
    )
    parser.add_argument(
        "--wait-s",
        type=float,
        default=2.0,
        help="wait this long for a subscriber to match before the first put",
    )
    parser.add_argument(
        "--as-agents",
        action="store_true",
        help="publish the agents' streams only and stand in for the recorded agents (hold "
        "their liveliness tokens, answer their map resync queries), so a fresh "
        "tandem-coordinator on the replay's fleet admits them and is re-run on the mission",
    )
    parser.add_argument(
        "--linger-s",
        type=float,
        default=2.0,
        help="with --as-agents: keep standing in this long after the last message",
    )
    parser.add_argument(
        "--info", action="store_true", help="print the recording's summary (JSON) and exit"
    )
    return finish_parser(parser)


def main(argv: Sequence[str] | None = None) -> int:
    """Check the file, then publish its messages (or describe it with --info)."""
    parser = build_parser()
    args = parse_client_args(parser, argv)
    if not args.wait_s >= 0:
        parser.error(f"--wait-s must be >= 0, got {args.wait_s}")
    if not args.linger_s >= 0:
        parser.error(f"--linger-s must be >= 0, got {args.linger_s}")
    stop = stop_on_signals()
    try:
        recording = read_recording(args.recording)
        if args.info:
            print(json.dumps(recording_summary(recording), indent=2))
            return 0
        with Bus(bus_config_from_args(args), stop=stop) as bus:
            stand_ins = StandIns(bus, recording, fleet=args.fleet) if args.as_agents else None
            result = replay(
                bus,
                recording,
                speed=args.speed,
                fleet=args.fleet,
                wait_s=args.wait_s,
                stop=stop,
                agents_only=args.as_agents,
                stand_ins=stand_ins,
                linger_s=args.linger_s,
            )
    except ConnectInterruptedError:
        return stop.exit_code
    except ERRORS as exc:
        return fail(PROG, exc)
    if not result.matched:
        print(
            f"{PROG}: warning: not every key had a subscriber when the replay began",
            file=sys.stderr,
        )
    print(
        f"{PROG}: published {result.published} of {len(recording.messages)} messages on "
        f"{result.keys} keys in {result.wall_time_s:.2f} s"
    )
    return stop.exit_code if stop.by_signal else 0


def run() -> NoReturn:
    """The console script: :func:`main`, then a hard exit with its code (see ``exit_process``)."""
    exit_process(main)


if __name__ == "__main__":
    run()
