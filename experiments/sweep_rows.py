"""The columns every sweep's rows begin with, and what a worker sends back for one run.

Each experiment's rows (:mod:`experiments.allocation_rows`, :mod:`experiments.teams_rows`)
add the columns of what it compares, then their own; CSV column order is field order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, Protocol, TypedDict, TypeVar

__all__ = ["Outcome", "Placed", "RowLike", "SettingColumns", "SettingRow", "setting_columns"]

R = TypeVar("R")
It = TypeVar("It")


class SettingColumns(TypedDict):
    """The first columns of every row: where the run went and with how many agents."""

    world: str
    ugvs: int
    mavs: int
    agents: int


class Placed(Protocol):
    """Where a run went and with how many vehicles: a spec's or a row's first fields."""

    @property
    def world(self) -> str: ...
    @property
    def ugvs(self) -> int: ...
    @property
    def mavs(self) -> int: ...


class RowLike(Placed, Protocol):
    """The fields of a run row that summaries and progress lines read."""

    @property
    def seed(self) -> int: ...
    @property
    def total_distance_m(self) -> float: ...
    @property
    def completed(self) -> bool: ...
    @property
    def stopped(self) -> str: ...


def setting_columns(spec: Placed) -> SettingColumns:
    """The first columns of a run's rows (agents: UGVs + MAVs)."""
    return SettingColumns(
        world=spec.world, ugvs=spec.ugvs, mavs=spec.mavs, agents=spec.ugvs + spec.mavs
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class SettingRow:
    """The fields of :class:`SettingColumns`, first in every row (agents: UGVs + MAVs)."""

    world: str
    ugvs: int
    mavs: int
    agents: int


@dataclass(frozen=True, slots=True, kw_only=True)
class Outcome(Generic[R, It]):
    """What a worker sends back for one run: its row and one row per iteration."""

    row: R
    iterations: tuple[It, ...]
