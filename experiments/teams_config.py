"""The team-mode experiment's sweep: its three modes, its settings and one run's spec.

Dewan et al. 2013 §VI, Fig. 5 compares the original (centralized) formulation with agents
partitioned into teams that plan on their own because "due to breakdown of communication
[...] the teams are unable to share information related to the map structure". The modes:

* ``centralized``: one IP over the whole fleet on the fused map, an ideal network
  (``--teams off --comm ideal``);
* ``teams``: team mode (§IV: Eq. 9-11 and one IP per team on the team's own map), an ideal
  network: the overhead of planning on the members' maps alone;
* ``teams-loss``: team mode with links that fail by range and a seeded loss rate
  (``--comm range:R,loss:P``): what the paper's breakdown of communication costs on top.
  As in ``tandem-sim explore``, ``auto`` then splits UGVs farther apart than R (20 m on
  an ideal network) unless ``team_split_m`` gives one split for both team modes.

``centralized`` and ``teams`` runs are reproducible by their seed; ``teams-loss`` runs were
not (the same seed drove 185-236 m in four runs of the corridor with 4 UGVs on a loaded
machine): average them over seeds rather than compare single runs.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field

from coordinator.allocation import ALLOCATORS
from coordinator.teams import TeamError, TeamFormationConfig
from experiments.errors import ExperimentError
from experiments.sweep import RunSpecBase, check_choices, check_sweep, grid
from experiments.sweep_args import parse_counts
from sims.comm import CommSpec, CommSpecError
from sims.scenario import ExploreScenario

__all__ = ["MODES", "RunSpec", "TeamsConfig", "parse_counts"]

#: The compared modes, in the order of every table and plot.
MODES = ("centralized", "teams", "teams-loss")


@dataclass(frozen=True, slots=True, kw_only=True)
class TeamsConfig:
    """The sweep: every world x UGV count x mode x seed ``0..runs-1``.

    Attributes:
        worlds: built-in world names or map/world files.
        ugvs: UGV counts (team mode needs two to form more than one team).
        mavs: MAVs in every run (each in the team of the UGV it follows).
        runs: seeded start poses per setting; the modes of one seed start alike.
        modes: names from :data:`MODES`.
        team_count: the team modes' ``--teams``: ``auto`` (Eq. 11 trigger, the paper's guess
            of the number of teams) or a fixed number of teams.
        lossy_comm: the ``teams-loss`` mode's ``--comm`` (range, line of sight, loss).
        team_split_m: UGVs farther apart than this are guessed to be in different teams
            (``auto``); None: as ``tandem-sim explore``, the comm range (so ``teams-loss``
            splits at its range) or 20 m on an ideal network. Give one value to compare the
            two team modes at the same split.
        allocator: the allocator of every run (the paper's: ``ip``).
        furnish: desks added to every world (seeded by the run's seed).
        max_iterations: iteration cap of every run.
        report_timeout_s: how long a coordinator waits for a lost report (simulated drives
            take no wall time, so a short wait changes nothing but the run's wall time).
        jobs: worker processes (1: run in this process).
    """

    worlds: tuple[str, ...]
    ugvs: tuple[int, ...]
    mavs: int = 0
    runs: int = 5
    modes: tuple[str, ...] = MODES
    team_count: str = "auto"
    lossy_comm: str = "range:10,loss:0.1"
    team_split_m: float | None = None
    allocator: str = "ip"
    furnish: int = 0
    max_iterations: int = 1000
    report_timeout_s: float = 2.0
    jobs: int = field(default_factory=lambda: os.cpu_count() or 1)

    def __post_init__(self) -> None:
        check_sweep(self)
        check_choices(self.modes, MODES, "mode")
        try:
            formation = TeamFormationConfig.from_option(self.team_count)
        except TeamError as exc:
            raise ExperimentError(f"team count: {exc}") from None
        if formation.mode == "off":
            raise ExperimentError(
                "team count 'off' is the centralized mode: give auto or a number of teams"
            )
        try:
            spec = CommSpec.parse(self.lossy_comm)
        except CommSpecError as exc:
            raise ExperimentError(f"lossy comm: {exc}") from None
        if spec.ideal:
            raise ExperimentError(
                f"lossy comm {self.lossy_comm!r} drops nothing: give a range and/or a loss, "
                "e.g. range:10,loss:0.1"
            )
        if self.allocator not in ALLOCATORS:
            raise ExperimentError(
                f"unknown allocator {self.allocator!r}; choose from {sorted(ALLOCATORS)}"
            )
        split = self.team_split_m
        if split is not None and not (math.isfinite(split) and split > 0):
            raise ExperimentError(f"team_split_m must be a finite number > 0, got {split}")
        if not (math.isfinite(self.report_timeout_s) and self.report_timeout_s > 0):
            raise ExperimentError(
                f"report_timeout_s must be a finite number > 0, got {self.report_timeout_s}"
            )

    def mode_settings(self, mode: str) -> tuple[str, str]:
        """``(teams, comm)`` of a mode, as ``tandem-sim explore`` spells them."""
        if mode == "centralized":
            return "off", "ideal"
        if mode == "teams":
            return self.team_count, "ideal"
        return self.team_count, str(CommSpec.parse(self.lossy_comm))

    def specs(self) -> list[RunSpec]:
        """Every run, seed by seed so that the modes of one setting finish together."""
        return [
            RunSpec(
                **cell,
                mode=m,
                teams=self.mode_settings(m)[0],
                comm=self.mode_settings(m)[1],
                team_split_m=self.team_split_m,
                allocator=self.allocator,
                report_timeout_s=self.report_timeout_s,
            )
            for cell, m in grid(self, self.modes)
        ]


@dataclass(frozen=True, slots=True, kw_only=True)
class RunSpec(RunSpecBase):
    """One run of the sweep: a mode is its ``teams`` and ``comm``."""

    mode: str
    teams: str
    comm: str
    team_split_m: float | None = None
    report_timeout_s: float = 2.0

    @property
    def variant(self) -> str:
        """What the sweep compares: the mode."""
        return self.mode

    def scenario(self) -> ExploreScenario:
        """The fleet's scenario."""
        return dataclasses.replace(
            RunSpecBase.scenario(self),
            teams=self.teams,
            comm=self.comm,
            team_split_m=self.team_split_m,
            report_timeout_s=self.report_timeout_s,
        )
