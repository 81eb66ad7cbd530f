"""Dewan et al. 2013 Fig. 4: UGV+MAV exploration by allocator, over seeded start poses.

§VI-B compares the IP allotment (Eq. 6-8) with incremental allotment (Burgard et al. 2005,
Sawhney et al. 2009) on three maps: (a)-(c) distance travelled per agent against the number
of agents, averaged over ten runs that differ in the agents' start poses; (d)-(f) computation
time per iteration; (g) time against the number of frontier clusters; (h) the IP with its
constraints on and relaxed; (i) IP and incremental, both relaxed.

One run is one in-process fleet (:func:`sims.fleet.run_in_process`: a router session and a
client session per vehicle) for one (world, UGV count, allocator, seed); the seed is the run
index and draws the start poses (and the desks of a ``furnish`` world), so the allocators of
one seed start from the same poses. Runs go to worker processes started with the ``spawn``
context (DESIGN.md: never fork once a Zenoh session is open).

Allocators are the registry's (:data:`coordinator.allocation.ALLOCATORS`) plus the relaxed
variants of Fig. 4(h)-(i) in :data:`VARIANTS`, which exist only for this experiment (the
coordinator's registry stays what ``--allocator`` offers): a variant is entered in the
registry for the duration of one run, in the process that runs it.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait

from experiments.allocation_config import AllocationConfig
from experiments.allocation_rows import RunOutcome
from experiments.allocation_run import run_one
from sims.scenario import ExploreScenario, scenario_world

__all__ = ["run_experiment"]


def _check_worlds(cfg: AllocationConfig) -> None:
    """Load every world once (seed 0) so a bad map fails before the first run."""
    for world in cfg.worlds:
        scenario_world(ExploreScenario(world=world, ugvs=1, furnish=cfg.furnish))


def _exit_with_parent(parent: int) -> None:
    """In a worker: end when the experiment's process is gone (killed, or SIGTERM, whose
    default action skips the pool's shutdown), instead of running its queue on as an orphan
    (seen: SIGTERM left both workers running)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(_PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


#: How often a worker checks that the experiment still runs.
_PARENT_POLL_S = 0.5


def run_experiment(
    cfg: AllocationConfig, progress: Callable[[RunOutcome], None] | None = None
) -> list[RunOutcome]:
    """Every run of ``cfg`` (``cfg.jobs`` worker processes, spawned), sorted by world, UGVs,
    allocator and seed; ``progress`` sees each outcome as it arrives.

    Raises:
        ExperimentError, SimError, GridMapError: a bad configuration or world.
    """
    _check_worlds(cfg)
    specs = cfg.specs()
    outcomes: list[RunOutcome] = []
    if cfg.jobs == 1:
        for spec in specs:
            outcomes.append(run_one(spec))
            if progress is not None:
                progress(outcomes[-1])
    else:
        context = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(
            max_workers=min(cfg.jobs, len(specs)),
            mp_context=context,
            initializer=_exit_with_parent,
            initargs=(os.getpid(),),
        )
        try:
            pending: set[Future[RunOutcome]] = {pool.submit(run_one, s) for s in specs}
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    outcomes.append(fut.result())
                    if progress is not None:
                        progress(outcomes[-1])
        finally:
            # On an error or Ctrl-C the queued runs are dropped; normal ends wait as usual.
            pool.shutdown(wait=True, cancel_futures=True)
    order = {name: i for i, name in enumerate(cfg.allocators)}
    outcomes.sort(
        key=lambda o: (
            cfg.worlds.index(o.row.world),
            o.row.ugvs,
            order[o.row.allocator],
            o.row.seed,
        )
    )
    return outcomes
