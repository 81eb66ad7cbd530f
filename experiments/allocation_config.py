"""The allocation experiment's sweep: its allocators, its settings and one run's spec.

Allocators are the registry's (:data:`coordinator.allocation.ALLOCATORS`) plus the relaxed
variants of Dewan et al. 2013 Fig. 4(h)-(i) in :data:`VARIANTS`, which exist only for this
experiment (the coordinator's registry stays what ``--allocator`` offers).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from coordinator.allocation import ALLOCATORS, Allocator, IncrementalAllocator, IpAllocator
from experiments.errors import ExperimentError
from sims.scenario import ExploreScenario
from sims.worlds import elevated_world_names, world_names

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


def parse_counts(text: str, what: str = "count") -> tuple[int, ...]:
    """``"4"``, ``"2..8"`` (inclusive) or a comma list of those, as sorted distinct ints.

    Raises:
        ExperimentError: not integers or ranges, an empty range (``8..2``), or a value < 1.
    """
    values: set[int] = set()
    for part in (p.strip() for p in text.split(",")):
        lo_text, sep, hi_text = part.partition("..")
        try:
            lo = int(lo_text)
            hi = int(hi_text) if sep else lo
        except ValueError:
            raise ExperimentError(
                f"{what} must be an integer, a range A..B or a comma list of them, got {text!r}"
            ) from None
        if hi < lo:
            raise ExperimentError(
                f"{what} range {part!r} is empty: give the smaller number first ({hi}..{lo})"
            )
        if lo < 1:
            raise ExperimentError(f"{what} must be >= 1, got {lo} in {text!r}")
        values.update(range(lo, hi + 1))
    return tuple(sorted(values))


def _known_world(name: str) -> bool:
    return name in world_names() or name in elevated_world_names() or Path(name).is_file()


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
        if not self.worlds:
            raise ExperimentError("give at least one world")
        unknown = [w for w in self.worlds if not _known_world(w)]
        if unknown:
            raise ExperimentError(
                f"unknown world(s) {unknown}; built-in worlds: "
                f"{sorted(world_names() + elevated_world_names())} (or a map/world file)"
            )
        if not self.ugvs or min(self.ugvs) < 1:
            raise ExperimentError(f"UGV counts must be >= 1, got {list(self.ugvs)}")
        bad = [a for a in self.allocators if a not in allocator_names()]
        if bad or not self.allocators:
            raise ExperimentError(
                f"unknown allocator(s) {bad}; choose from {allocator_names()}"
                if bad
                else "give at least one allocator"
            )
        for name in ("runs", "max_iterations", "jobs"):
            if getattr(self, name) < 1:
                raise ExperimentError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("mavs", "furnish"):
            if getattr(self, name) < 0:
                raise ExperimentError(f"{name} must be >= 0, got {getattr(self, name)}")

    def specs(self) -> list[RunSpec]:
        """Every run, seed by seed so that the allocators of one setting finish together."""
        return [
            RunSpec(
                world=w,
                ugvs=n,
                mavs=self.mavs,
                allocator=a,
                seed=s,
                furnish=self.furnish,
                max_iterations=self.max_iterations,
            )
            for w in self.worlds
            for n in self.ugvs
            for s in range(self.runs)
            for a in self.allocators
        ]


@dataclass(frozen=True, slots=True, kw_only=True)
class RunSpec:
    """One run of the sweep."""

    world: str
    ugvs: int
    mavs: int
    allocator: str
    seed: int
    furnish: int = 0
    max_iterations: int = 1000

    def scenario(self) -> ExploreScenario:
        """The fleet's scenario (the allocator by name, a variant included)."""
        return ExploreScenario(
            world=self.world,
            ugvs=self.ugvs,
            mavs=self.mavs,
            allocator=self.allocator,
            seed=self.seed,
            furnish=self.furnish,
            max_iterations=self.max_iterations,
        )
