"""The allocation experiment's sweep: its allocators, its settings and one run's spec.

Allocators are the registry's (:data:`coordinator.allocation.ALLOCATORS`) plus the relaxed
variants of Dewan et al. 2013 Fig. 4(h)-(i) in :data:`VARIANTS`, which exist only for this
experiment (the coordinator's registry stays what ``--allocator`` offers).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field

from coordinator.allocation import ALLOCATORS, Allocator, IncrementalAllocator, IpAllocator
from experiments.sweep import RunSpecBase, check_choices, check_sweep, grid
from experiments.sweep_args import parse_counts

__all__ = [
    "VARIANTS",
    "AllocationConfig",
    "RunSpec",
    "allocator_names",
    "parse_counts",
]

#: Fig. 4(h)-(i): the programs without the visibility constraint (Eq. 7) and without the
#: minimum distance C between allotted goals (§III-C.3).
VARIANTS: dict[str, Callable[[], Allocator]] = {
    "ip-relaxed": lambda: IpAllocator(visibility=False, separation=False),
    "incremental-relaxed": lambda: IncrementalAllocator(visibility=False, separation=False),
}


def allocator_names() -> list[str]:
    """Every allocator the experiment can run: the registry's, then the relaxed variants."""
    return sorted(ALLOCATORS) + sorted(VARIANTS)


@dataclass(frozen=True, slots=True, kw_only=True)
class AllocationConfig:
    """The sweep: every world x UGV count x allocator x seed ``0..runs-1``.

    Attributes:
        worlds: built-in world names or map/world files.
        ugvs: UGV counts (the x axis of Fig. 4(a)-(f) is UGVs + MAVs).
        mavs: MAVs in every run.
        runs: seeded start poses per setting (the paper: ten).
        allocators: names of :func:`allocator_names`.
        furnish: desks added to every world (seeded by the run's seed).
        max_iterations: iteration cap of every run (a run that hits it is not completed).
        jobs: worker processes (1: run in this process).
    """

    worlds: tuple[str, ...]
    ugvs: tuple[int, ...]
    mavs: int = 2
    runs: int = 10
    allocators: tuple[str, ...] = ("ip", "incremental", "nearest")
    furnish: int = 0
    max_iterations: int = 1000
    jobs: int = field(default_factory=lambda: os.cpu_count() or 1)

    def __post_init__(self) -> None:
        check_sweep(self)
        check_choices(self.allocators, allocator_names(), "allocator")

    def specs(self) -> list[RunSpec]:
        """Every run, seed by seed so that the allocators of one setting finish together."""
        return [RunSpec(**cell, allocator=a) for cell, a in grid(self, self.allocators)]


@dataclass(frozen=True, slots=True, kw_only=True)
class RunSpec(RunSpecBase):
    """One run of the sweep (its scenario names the allocator, a variant included)."""

    @property
    def variant(self) -> str:
        """What the sweep compares: the allocator."""
        return self.allocator
