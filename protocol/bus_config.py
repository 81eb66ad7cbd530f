"""How to open a bus session: mode, endpoints, scouting, lease and shared memory.

The fields mirror the Zenoh examples' flags; :func:`protocol.bus.zenoh_config` turns a
:class:`BusConfig` into Zenoh's own configuration (that module alone imports ``zenoh``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Final, Literal

from protocol.config import load_config
from protocol.errors import BusError

__all__ = ["MODES", "BusConfig", "Mode"]

Mode = Literal["router", "client", "peer"]
MODES: Final = ("router", "client", "peer")


@dataclass(frozen=True, slots=True, kw_only=True)
class BusConfig:
    """How to open a session; the fields mirror the Zenoh examples' flags."""

    mode: Mode = "client"
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    config_file: str | None = None
    multicast_scouting: bool = False
    lease_s: float | None = None
    shared_memory: bool | None = None

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise BusError(f"mode must be one of {MODES}, got {self.mode!r}")
        if self.lease_s is not None and not (0.05 <= self.lease_s <= 3600):
            raise BusError(f"lease_s must be between 0.05 and 3600 s, got {self.lease_s}")
        for endpoint in (*self.connect, *self.listen):
            if "/" not in endpoint:
                raise BusError(
                    f"endpoint {endpoint!r} must name a protocol, e.g. tcp/127.0.0.1:7447"
                )

    @classmethod
    def from_file(cls, path: str | Path) -> BusConfig:
        """Load from a TOML file of field names (missing keys keep their defaults)."""
        return load_config(cls, path)
