"""Dewan et al. 2013 Fig. 5: centralized vs team mode vs team mode with comm loss.

§VI: "Further results when the agents get partitioned into multiple teams and the
optimization is run distributively on each team is shown in fig. (5) [...] the teams are
unable to share information related to the map structure amongst them. This results in an
area being explored multiple times and can be seen in increased distances when compared
with original formulation in fig. 5(a). Fig. 5(b) shows comparison on the basis of
computational time."

One run is one in-process fleet (:func:`sims.fleet.run_in_process`) for one (world, UGV
count, mode, seed) of :class:`~experiments.teams_config.TeamsConfig`; the seed is the run
index and draws the start poses (and the comm model's losses), so the modes of one seed
start from the same poses. Runs go to worker processes started with the ``spawn`` context
(DESIGN.md: never fork once a Zenoh session is open), each of which ends when the
experiment's process is gone.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait

from experiments.teams_config import TeamsConfig
from experiments.teams_rows import RunOutcome
from experiments.teams_run import run_one
from sims.scenario import ExploreScenario, scenario_world

__all__ = ["run_experiment"]

#: How often a worker checks that the experiment still runs.
_PARENT_POLL_S = 0.5


def _exit_with_parent(parent: int) -> None:
    """In a worker: end when the experiment's process is gone (killed, or SIGTERM, whose
    default action skips the pool's shutdown), instead of running its queue on as an orphan."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(_PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _check_worlds(cfg: TeamsConfig) -> None:
    """Load every world once (seed 0) so a bad map fails before the first run."""
    for world in cfg.worlds:
        scenario_world(ExploreScenario(world=world, ugvs=1, furnish=cfg.furnish))


def run_experiment(
    cfg: TeamsConfig, progress: Callable[[RunOutcome], None] | None = None
) -> list[RunOutcome]:
    """Every run of ``cfg`` (``cfg.jobs`` worker processes, spawned), sorted by world, UGVs,
    mode and seed; ``progress`` sees each outcome as it arrives.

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
        pool = ProcessPoolExecutor(
            max_workers=min(cfg.jobs, len(specs)),
            mp_context=multiprocessing.get_context("spawn"),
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
    order = {name: i for i, name in enumerate(cfg.modes)}
    outcomes.sort(
        key=lambda o: (
            cfg.worlds.index(o.row.world),
            o.row.ugvs,
            order[o.row.mode],
            o.row.seed,
        )
    )
    return outcomes
