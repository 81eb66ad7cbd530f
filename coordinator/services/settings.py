"""A coordinator's planning settings as a ``--config`` file, for the UGVs that stand in for it.

A stand-in coordinator (:mod:`coordinator.services.stand_in`) is started by a UGV process
that knows the world and the bus, not how the centre was told to plan. The centre therefore
answers queries on ``coord/settings`` with a :class:`~protocol.messages.PlannerSettings`: its
allocator's name and :func:`planning_toml` of its configuration, which the host hands to the
stand-in as ``--allocator`` and ``--config``. Only the fields that say how to plan travel
(:data:`PLANNING_FIELDS`); the fleet, the world, the epoch, the agents to wait for and the
stand-in's own role are the stand-in's.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from typing import Any, Final

from coordinator.services.config import CoordinatorConfig
from protocol import codec
from protocol.messages import PlannerSettings

__all__ = ["PLANNING_FIELDS", "config_toml", "planning_toml", "settings_payload"]

#: The :class:`CoordinatorConfig` fields a stand-in takes from the centre.
PLANNING_FIELDS: Final = (
    "max_iterations",
    "report_timeout_s",
    "map_wait_s",
    "partition_timeout_s",
    "exploration",
    "team",
    "teams",
)


def _literal(value: Any, where: str) -> str:
    """``value`` as a TOML literal."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_literal(v, where) for v in value) + "]"
    raise TypeError(f"{where}: no TOML form for {type(value).__name__}")


def _table(obj: Any, name: str, out: list[str]) -> None:
    """``obj``'s fields as the TOML table ``name`` (nested dataclasses as sub-tables)."""
    nested: list[tuple[str, Any]] = []
    out.append(f"[{name}]")
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            nested.append((f"{name}.{f.name}", value))
        elif value is None:
            if f.default is not None:
                raise ValueError(f"{name}.{f.name} is None; TOML cannot say so")
            # Left out: the field's default, None, is what loading gives.
        else:
            out.append(f"{f.name} = {_literal(value, f'{name}.{f.name}')}")
    for sub, value in nested:
        _table(value, sub, out)


def config_toml(fields: Mapping[str, Any]) -> str:
    """Top-level ``fields`` of a ``--config`` file as TOML: values first, then dataclasses as
    tables (nested ones as sub-tables). Loading it (:func:`protocol.config.load_config`)
    gives the values back exactly; a field left out keeps its default."""
    lines = [
        f"{name} = {_literal(value, name)}"
        for name, value in fields.items()
        if not dataclasses.is_dataclass(value)
    ]
    for name, value in fields.items():
        if dataclasses.is_dataclass(value):
            _table(value, name, lines)
    return "\n".join(lines) + "\n"


def planning_toml(config: CoordinatorConfig) -> str:
    """The :data:`PLANNING_FIELDS` of ``config`` as a ``tandem-coordinator --config`` file."""
    return config_toml({name: getattr(config, name) for name in PLANNING_FIELDS})


def settings_payload(config: CoordinatorConfig, allocator: str) -> bytes:
    """The encoded answer to a settings query: how this coordinator plans."""
    message = PlannerSettings(
        issuer=config.issuer, allocator=allocator, config_toml=planning_toml(config)
    )
    return codec.encode(message)
