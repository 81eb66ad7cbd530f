"""The flags every tandem command shares: bus, vehicle, config file, quick, version, list-worlds.

Same flag, same meaning and default in every command; values
come from the config file first, then from the flags given on the command line.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from protocol.bus_config import MODES, BusConfig, Mode
from protocol.config import config_from_mapping, read_toml

__all__ = [
    "ConfigFile",
    "add_bus_arguments",
    "add_config_file",
    "add_list_worlds",
    "add_quick",
    "add_vehicle_arguments",
    "add_version",
    "attach_negative_values",
    "bus_config_from_args",
    "config_from_args",
    "flags_given",
    "overrides",
    "parse_xy",
    "tandem_version",
]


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


def add_config_file(parser: argparse.ArgumentParser, config_class: str) -> None:
    """``--config FILE.toml``: the command's ``config_class`` settings, flags on top."""
    parser.add_argument(
        "--config",
        action=ConfigFile,
        help=f"a TOML file of {config_class} settings; flags given on the command line override it",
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
