"""Dewan et al. 2013 Fig. 4: UGV+MAV exploration by allocator, over seeded start poses.

§VI-B compares the IP allotment (Eq. 6-8) with incremental allotment (Burgard et al. 2005,
Sawhney et al. 2009) on three maps: (a)-(c) distance travelled per agent against the number
of agents, averaged over ten runs that differ in the agents' start poses; (d)-(f) computation
time per iteration; (g) time against the number of frontier clusters; (h) the IP with its
constraints on and relaxed; (i) IP and incremental, both relaxed.

One run is one in-process fleet (:func:`sims.fleet.run_in_process`: a router session and a
client session per vehicle) for one (world, UGV count, allocator, seed); the seed is the run
index and draws the start poses (and the desks of a ``furnish`` world), so the allocators of
one seed start from the same poses. Runs go to the spawned workers of
:func:`experiments.sweep.run_sweep`.

Allocators are the registry's (:data:`coordinator.allocation.ALLOCATORS`) plus the relaxed
variants of Fig. 4(h)-(i) in :data:`VARIANTS`, which exist only for this experiment (the
coordinator's registry stays what ``--allocator`` offers): a variant is entered in the
registry for the duration of one run, in the process that runs it.
"""

from __future__ import annotations

from collections.abc import Callable

from experiments.allocation_config import AllocationConfig
from experiments.allocation_rows import RunOutcome
from experiments.allocation_run import run_one
from experiments.sweep import check_worlds, run_sweep

__all__ = ["run_experiment"]


def run_experiment(
    cfg: AllocationConfig, progress: Callable[[RunOutcome], None] | None = None
) -> list[RunOutcome]:
    """Every run of ``cfg`` (``cfg.jobs`` worker processes, spawned), sorted by world, UGVs,
    allocator and seed; ``progress`` sees each outcome as it arrives.

    Raises:
        ExperimentError, SimError, GridMapError: a bad configuration or world.
    """
    check_worlds(cfg)
    return run_sweep(cfg.specs(), run_one, jobs=cfg.jobs, progress=progress)
