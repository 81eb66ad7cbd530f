"""What the exploration sweeps share: the run grid, its checks and the spawned worker pool.

A sweep (:mod:`experiments.allocation`, :mod:`experiments.teams`) runs one exploration per
world x UGV count x seed x *variant* (the thing compared: an allocator, a team mode). Runs
go to worker processes started with the ``spawn`` context (DESIGN.md: never fork once a
Zenoh session is open), each of which ends when the experiment's process is gone.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, TypedDict, TypeVar

from experiments.errors import ExperimentError
from experiments.sweep_rows import Placed
from sims.scenario import ExploreScenario, scenario_world
from sims.worlds import elevated_world_names, world_names

__all__ = [
    "GridCell",
    "RunSpecBase",
    "SweepConfig",
    "SweepSpec",
    "check_choices",
    "check_sweep",
    "check_worlds",
    "grid",
    "run_sweep",
]

#: How often a worker checks that the experiment still runs.
_PARENT_POLL_S = 0.5


class SweepConfig(Protocol):
    """The settings every sweep has (each experiment's config adds its own)."""

    @property
    def worlds(self) -> tuple[str, ...]: ...
    @property
    def ugvs(self) -> tuple[int, ...]: ...
    @property
    def mavs(self) -> int: ...
    @property
    def runs(self) -> int: ...
    @property
    def furnish(self) -> int: ...
    @property
    def max_iterations(self) -> int: ...
    @property
    def jobs(self) -> int: ...


class SweepSpec(Placed, Protocol):
    """What orders a run among the others: its cell of the grid."""

    @property
    def seed(self) -> int: ...
    @property
    def variant(self) -> str: ...


@dataclass(frozen=True, slots=True, kw_only=True)
class RunSpecBase:
    """What every run of a sweep sets: its world, fleet, allocator, seed and caps."""

    world: str
    ugvs: int
    mavs: int
    allocator: str = "ip"
    seed: int = 0
    furnish: int = 0
    max_iterations: int = 1000

    def scenario(self) -> ExploreScenario:
        """The fleet's scenario (the allocator by name)."""
        return ExploreScenario(
            world=self.world,
            ugvs=self.ugvs,
            mavs=self.mavs,
            allocator=self.allocator,
            seed=self.seed,
            furnish=self.furnish,
            max_iterations=self.max_iterations,
        )


S = TypeVar("S", bound=SweepSpec)
T = TypeVar("T")


def _known_world(name: str) -> bool:
    return name in world_names() or name in elevated_world_names() or Path(name).is_file()


def check_sweep(cfg: SweepConfig) -> None:
    """Check the settings every sweep has.

    Raises:
        ExperimentError: no or unknown worlds, a UGV count < 1, runs, max_iterations or
            jobs < 1, or mavs or furnish < 0.
    """
    if not cfg.worlds:
        raise ExperimentError("give at least one world")
    unknown = [w for w in cfg.worlds if not _known_world(w)]
    if unknown:
        raise ExperimentError(
            f"unknown world(s) {unknown}; built-in worlds: "
            f"{sorted(world_names() + elevated_world_names())} (or a map/world file)"
        )
    if not cfg.ugvs or min(cfg.ugvs) < 1:
        raise ExperimentError(f"UGV counts must be >= 1, got {list(cfg.ugvs)}")
    for name in ("runs", "max_iterations", "jobs"):
        if getattr(cfg, name) < 1:
            raise ExperimentError(f"{name} must be >= 1, got {getattr(cfg, name)}")
    for name in ("mavs", "furnish"):
        if getattr(cfg, name) < 0:
            raise ExperimentError(f"{name} must be >= 0, got {getattr(cfg, name)}")


def check_choices(given: Sequence[str], known: Sequence[str], what: str) -> None:
    """Check that ``given`` names at least one of ``known`` and nothing else.

    Raises:
        ExperimentError: ``unknown <what>(s) [...]; choose from [...]`` or none given.
    """
    bad = [g for g in given if g not in known]
    if bad:
        raise ExperimentError(f"unknown {what}(s) {bad}; choose from {list(known)}")
    if not given:
        raise ExperimentError(f"give at least one {what}")


def check_worlds(cfg: SweepConfig) -> None:
    """Load every world once (seed 0) so a bad map fails before the first run."""
    for world in cfg.worlds:
        scenario_world(ExploreScenario(world=world, ugvs=1, furnish=cfg.furnish))


class GridCell(TypedDict):
    """The :class:`RunSpecBase` fields of one run but its allocator."""

    world: str
    ugvs: int
    mavs: int
    seed: int
    furnish: int
    max_iterations: int


def grid(cfg: SweepConfig, variants: Sequence[str]) -> Iterator[tuple[GridCell, str]]:
    """The cell and variant of every run, seed by seed so that the variants of one setting
    finish together."""
    for world in cfg.worlds:
        for ugvs in cfg.ugvs:
            for seed in range(cfg.runs):
                cell = GridCell(
                    world=world,
                    ugvs=ugvs,
                    mavs=cfg.mavs,
                    seed=seed,
                    furnish=cfg.furnish,
                    max_iterations=cfg.max_iterations,
                )
                for variant in variants:
                    yield cell, variant


def _exit_with_parent(parent: int) -> None:
    """In a worker: end when the experiment's process is gone (killed, or SIGTERM, whose
    default action skips the pool's shutdown), instead of running its queue on as an orphan
    (seen: SIGTERM left both workers running)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(_PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def run_sweep(
    specs: Sequence[S],
    run_one: Callable[[S], T],
    *,
    jobs: int,
    progress: Callable[[T], None] | None = None,
) -> list[T]:
    """``run_one`` of every spec (``jobs`` worker processes, spawned; 1: in this process),
    sorted by world and variant (in the order they first appear in ``specs``), UGVs and
    seed; ``progress`` sees each result as it arrives."""
    results: dict[int, T] = {}
    if jobs == 1:
        for i, spec in enumerate(specs):
            results[i] = run_one(spec)
            if progress is not None:
                progress(results[i])
    else:
        pool = ProcessPoolExecutor(
            max_workers=min(jobs, len(specs)),
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_exit_with_parent,
            initargs=(os.getpid(),),
        )
        try:
            index: dict[Future[T], int] = {pool.submit(run_one, s): i for i, s in enumerate(specs)}
            pending = set(index)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    results[index[fut]] = fut.result()
                    if progress is not None:
                        progress(results[index[fut]])
        finally:
            # On an error or Ctrl-C the queued runs are dropped; normal ends wait as usual.
            pool.shutdown(wait=True, cancel_futures=True)
    worlds = list(dict.fromkeys(s.world for s in specs))
    variants = list(dict.fromkeys(s.variant for s in specs))

    def key(i: int) -> tuple[int, int, int, int]:
        s = specs[i]
        return worlds.index(s.world), s.ugvs, variants.index(s.variant), s.seed

    return [results[i] for i in sorted(results, key=key)]
