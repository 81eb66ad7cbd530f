"""What every tandem command shares: one error style, help format, map loading, signals.

User errors (a bad flag value, a missing file, a map that cannot be read, a fleet that did not
start) print ``prog: error: ...`` on stderr and exit 2, with no traceback, as argparse itself
does; Ctrl-C and SIGTERM set a stop event that every waiting loop checks.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import logging
import math
import os
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any, NoReturn, TypeVar

from agents.errors import AgentError
from coordinator.errors import CoordinatorError
from gridmap.errors import GridMapError
from gridmap.map_server import load_map
from gridmap.occupancy import OccupancyMap
from protocol.bus_config import MODES, BusConfig, Mode
from protocol.config import config_from_mapping, read_toml
from protocol.errors import ProtocolError

__all__ = [
    "USER_ERRORS",
    "CliError",
    "ConfigFile",
    "HelpFormatter",
    "StopSignal",
    "add_bus_arguments",
    "add_config_file",
    "add_list_worlds",
    "add_quick",
    "add_vehicle_arguments",
    "add_version",
    "attach_negative_values",
    "bus_config_from_args",
    "check_out_dir",
    "config_from_args",
    "configure_logging",
    "exit_process",
    "fail",
    "flags_given",
    "is_map_path",
    "is_world_file",
    "load_occupancy",
    "new_epoch",
    "overrides",
    "parse_xy",
    "stop_on_signals",
    "tandem_version",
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


def add_version(parser: argparse.ArgumentParser) -> None:
    """``--version``: the installed tandem distribution's version."""
    parser.add_argument("--version", action="version", version=f"%(prog)s {tandem_version()}")


def tandem_version() -> str:
    """The version of the installed ``tandem`` distribution ("unknown" when not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("tandem")
    except PackageNotFoundError:
        return "unknown"


class _OnSight(argparse.Action):
    """A flag without a value that calls ``act(parser, namespace)`` where it is written."""

    def __init__(
        self,
        option_strings: Sequence[str],
        dest: str,
        *,
        act: Callable[[argparse.ArgumentParser, argparse.Namespace], None],
        **kwargs: Any,
    ) -> None:
        super().__init__(option_strings, dest, nargs=0, **kwargs)
        self.act = act

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: object,
        option_string: str | None = None,
    ) -> None:
        self.act(parser, namespace)


def add_list_worlds(parser: argparse.ArgumentParser) -> None:
    """``--list-worlds``: print the built-in worlds, one a line (the floor maps, then the
    worlds with desks), and exit."""

    def list_worlds(parser: argparse.ArgumentParser, namespace: argparse.Namespace) -> None:
        from sims.worlds import elevated_world_names, world_names

        print("\n".join([*world_names(), *elevated_world_names()]))
        parser.exit(0)

    parser.add_argument(
        "--list-worlds", action=_OnSight, act=list_worlds, help="print the built-in worlds and exit"
    )


def flags_given(parser: argparse.ArgumentParser, argv: Sequence[str]) -> set[str]:
    """Destinations of the options of ``parser`` written in ``argv`` (short or long).

    Used to let a ``--config`` file supply the values the command line does not override.
    """
    options = parser._option_string_actions
    given: set[str] = set()
    for word in argv:
        action = options.get(word.split("=", 1)[0]) if word.startswith("-") else None
        if action is not None:
            given.add(action.dest)
    return given


def overrides(
    args: argparse.Namespace,
    argv: Sequence[str],
    parser: argparse.ArgumentParser,
    flags: Mapping[str, str],
) -> dict[str, Any]:
    """Config fields set by flags: every flag without ``--config``, else those written in argv.

    ``flags`` maps a flag's destination to the config field it sets.
    """
    given = flags_given(parser, argv)
    return {
        field: getattr(args, dest)
        for dest, field in flags.items()
        if args.config is None or dest in given
    }


if TYPE_CHECKING:
    from _typeshed import DataclassInstance

C = TypeVar("C", bound="DataclassInstance")


def config_from_args(
    cls: type[C],
    args: argparse.Namespace,
    argv: Sequence[str],
    parser: argparse.ArgumentParser,
    flags: Mapping[str, str],
    *,
    file_defaults: Mapping[str, Any] | None = None,
    **fixed: Any,
) -> C:
    """A command's ``...Config``: the ``--config`` file (if any), then the flags given.

    Without ``--config`` every flag of ``flags`` (destination -> field) sets its field; with
    it, only the flags written in ``argv`` override the file. ``file_defaults`` are fields a
    file may leave out (an agent's id comes from ``--id``); ``fixed`` always wins.

    Raises:
        ConfigError: the file cannot be read, is not TOML, or holds unknown keys or bad values.
    """
    data = dict(file_defaults or {})
    if args.config is not None:
        data.update(read_toml(args.config))
    base = config_from_mapping(cls, data, where=str(args.config or "the command line"))
    return dataclasses.replace(base, **overrides(args, argv, parser, flags), **fixed)


def new_epoch() -> int:
    """A process identity, not simulation logic: a restarted process is a new epoch (µs)."""
    return time.time_ns() // 1000


def add_config_file(parser: argparse.ArgumentParser, config_class: str) -> None:
    """``--config FILE.toml``: the command's ``config_class`` settings, flags on top."""
    parser.add_argument(
        "--config",
        action=ConfigFile,
        help=f"a {config_class} TOML file; flags given on the command line override it",
    )


def add_vehicle_arguments(
    parser: argparse.ArgumentParser,
    *,
    vehicle: str,
    robot_radius_m: float,
    speed_mps: float,
    laser_range_m: float,
    horizon_m: float,
) -> None:
    """The flags that mean one thing, with one default, wherever a vehicle is described
    (``tandem-agent`` for its one vehicle, ``tandem-sim explore`` for every UGV)."""
    parser.add_argument(
        "--robot-radius-m",
        type=float,
        default=robot_radius_m,
        help=f"{vehicle} radius: paths keep this far from walls",
    )
    parser.add_argument(
        "--speed-mps", type=float, default=speed_mps, help=f"{vehicle} speed in m/s"
    )
    parser.add_argument(
        "--laser-range-m", type=float, default=laser_range_m, help="a UGV's laser range in m"
    )
    parser.add_argument(
        "--horizon-m",
        type=float,
        default=horizon_m,
        help="distance driven per iteration before replanning",
    )


class ConfigFile(argparse.Action):
    """``--config FILE.toml``: the command's own settings (a ``...Config`` TOML file).

    Before this release ``--config`` named the Zenoh json5 file, which is now
    ``-c/--zenoh-config``; a ``--config`` that is not ``.toml`` still goes to Zenoh, with a
    warning, for one release.
    """

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        kwargs.setdefault("metavar", "FILE.toml")
        kwargs.setdefault("default", None)
        super().__init__(option_strings, dest, **kwargs)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: object,
        option_string: str | None = None,
    ) -> None:
        path = Path(str(values))
        if path.suffix.lower() != ".toml" and hasattr(namespace, "zenoh_config"):
            warnings.warn(
                f"--config {path} is read as the Zenoh configuration; say -c/--zenoh-config "
                "(--config is the command's TOML settings; the old spelling goes next release)",
                FutureWarning,
                stacklevel=2,
            )
            namespace.zenoh_config = str(path)
            return
        setattr(namespace, self.dest, path)


def add_quick(parser: argparse.ArgumentParser, quick: dict[str, object]) -> None:
    """``--quick``: small settings for a first look; flags given explicitly still win.

    ``quick`` maps destinations to their quick values; they replace the defaults of flags
    that the command line does not give.
    """

    def shrink(parser: argparse.ArgumentParser, namespace: argparse.Namespace) -> None:
        namespace.quick = True
        for dest, value in quick.items():
            if getattr(namespace, dest) == parser.get_default(dest):
                setattr(namespace, dest, value)

    sizes = ", ".join(f"{d.replace('_', '-')} {_as_written(v)}" for d, v in quick.items())
    parser.add_argument(
        "--quick",
        action=_OnSight,
        act=shrink,
        default=False,
        help=f"a small run in seconds ({sizes}); explicit flags win",
    )


def _as_written(value: object) -> str:
    """A value as it is written on the command line: a tuple as ``4,8``."""
    if isinstance(value, tuple):
        return ",".join(str(v) for v in value)
    return str(value)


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


def check_out_dir(path: Path) -> None:
    """Fail now, not after a long run, if results cannot be written under ``path``.

    Raises:
        CliError: ``path`` is an existing file, or the folder cannot be created or written.
    """
    if path.exists() and not path.is_dir():
        raise CliError(f"--out {path} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".tandem-write-check"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise CliError(f"cannot write results under --out {path}: {exc.strerror}") from exc


def attach_negative_values(argv: Sequence[str], flags: Sequence[str]) -> list[str]:
    """``--start -5,0`` as ``--start=-5,0``: argparse takes ``-5,0`` for an option (it only
    knows plain negative numbers), so a coordinate flag's value that starts with a minus is
    attached to its flag before parsing."""
    words = list(argv)
    out: list[str] = []
    i = 0
    while i < len(words):
        word = words[i]
        value = words[i + 1] if i + 1 < len(words) else ""
        if word in flags and len(value) > 1 and value[0] == "-" and value[1] in "0123456789.":
            out.append(f"{word}={value}")
            i += 2
            continue
        out.append(word)
        i += 1
    return out


def parse_xy(text: str) -> tuple[float, float]:
    """Parse ``X,Y`` in metres (argparse ``type``)."""
    try:
        x_text, y_text = text.split(",")
        x, y = float(x_text), float(y_text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected X,Y in metres, got {text!r}") from exc
    if not (math.isfinite(x) and math.isfinite(y)):
        raise argparse.ArgumentTypeError(f"X,Y must be finite numbers, got {text!r}")
    return x, y


def add_bus_arguments(parser: argparse.ArgumentParser, *, default_mode: Mode) -> None:
    """Add the Zenoh examples' flags (-m, -e/--connect, -l/--listen, -c/--zenoh-config)."""
    group = parser.add_argument_group("zenoh")
    group.add_argument(
        "-m", "--mode", choices=MODES, default=default_mode, help="Zenoh session mode"
    )
    group.add_argument(
        "-e",
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable)",
    )
    group.add_argument(
        "-l",
        "--listen",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable)",
    )
    group.add_argument(
        "-c",
        "--zenoh-config",
        default=None,
        metavar="FILE",
        help="a Zenoh json5 configuration file (flags override it)",
    )
    group.add_argument("--lease-s", type=float, default=None, help="link lease in seconds")
    group.add_argument(
        "--multicast-scouting", action="store_true", help="enable multicast discovery"
    )


def bus_config_from_args(args: argparse.Namespace) -> BusConfig:
    """The BusConfig that :func:`add_bus_arguments` flags describe."""
    return BusConfig(
        mode=args.mode,
        connect=tuple(args.connect),
        listen=tuple(args.listen),
        config_file=args.zenoh_config,
        multicast_scouting=args.multicast_scouting,
        lease_s=args.lease_s,
    )
