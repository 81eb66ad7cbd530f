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
start from the same poses. Runs go to the spawned workers of
:func:`experiments.sweep.run_sweep`.
"""

from __future__ import annotations

from collections.abc import Callable

from experiments.sweep import check_worlds, run_sweep
from experiments.teams_config import TeamsConfig
from experiments.teams_rows import RunOutcome
from experiments.teams_run import run_one

__all__ = ["run_experiment"]


def run_experiment(
    cfg: TeamsConfig, progress: Callable[[RunOutcome], None] | None = None
) -> list[RunOutcome]:
    """Every run of ``cfg`` (``cfg.jobs`` worker processes, spawned), sorted by world, UGVs,
    mode and seed; ``progress`` sees each outcome as it arrives.

    Raises:
        ExperimentError, SimError, GridMapError: a bad configuration or world.
    """
    check_worlds(cfg)
    return run_sweep(cfg.specs(), run_one, jobs=cfg.jobs, progress=progress)
