"""One dynamic tracking run as a library call, and the registry of the ways to solve its steps.

A *runner* opens what the solves of a run need and yields a ``TrackingSolver``: nothing for
the coordinator's centralized solvers (every entry of ``coordinator.tracking.SOLVERS``), a
loopback router with one client session and worker thread per robot for ``"p2p"`` (the
local algorithm run peer to peer, ``sims.tracking_p2p``). :data:`RUNNERS` is the one
registry ``tandem-sim track`` reads; :func:`run_track` runs a :class:`TrackConfig` and
returns a :class:`TrackRun`, which owns its CSV rows and its summary.
"""

from __future__ import annotations

import contextlib
import dataclasses
import statistics
import threading
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Final

import numpy as np

from coordinator.tracking.registry import SOLVERS
from coordinator.tracking.solver import SolverFactory, SolverOptions, TrackingSolver
from sims.endpoints import free_loopback_endpoint
from sims.errors import TrackingRunError
from sims.tracking_p2p import P2PConfig, P2PFleet, P2PSolver
from sims.tracking_sim import StepRecord, StepView, TrackScenario, run_scenario

__all__ = ["RUNNERS", "Runner", "RunnerOptions", "TrackConfig", "TrackRun", "run_track"]


@dataclass(frozen=True, slots=True, kw_only=True)
class RunnerOptions:
    """What a runner is opened with.

    Attributes:
        solver: The solver options (``h`` and ``epsilon`` also set the p2p fleet's algorithm).
        robot_ids: The robots of every problem the solver will see.
        endpoint: Where the p2p fleet's router listens (None: a free loopback port).
    """

    solver: SolverOptions
    robot_ids: tuple[int, ...]
    endpoint: str | None = None


#: Opens a solver for one run; leaving the context closes what it opened.
Runner = Callable[[RunnerOptions], contextlib.AbstractContextManager[TrackingSolver]]


def _centralized(factory: SolverFactory) -> Runner:
    """A runner around a coordinator solver, which needs nothing opened."""

    def open_solver(options: RunnerOptions) -> contextlib.AbstractContextManager[TrackingSolver]:
        return contextlib.nullcontext(factory(options.solver))

    return open_solver


@contextlib.contextmanager
def _peer_to_peer(options: RunnerOptions) -> Iterator[TrackingSolver]:
    """The local algorithm over Zenoh: one session and thread per robot on one router."""
    cfg = P2PConfig(
        endpoint=options.endpoint or free_loopback_endpoint(),
        h=options.solver.h,
        epsilon=options.solver.epsilon,
    )
    with P2PFleet(options.robot_ids, cfg) as fleet:
        yield P2PSolver(fleet)


#: Every way to solve the steps of a run: the coordinator's solvers, in their registry's
#: order, then ``p2p`` (the ``local`` algorithm peer to peer, with identical choices).
RUNNERS: Final[Mapping[str, Runner]] = MappingProxyType(
    {**{name: _centralized(factory) for name, factory in SOLVERS.items()}, "p2p": _peer_to_peer}
)


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackConfig:
    """One ``tandem-sim track`` run.

    Attributes:
        scenario: The simulated MAVs, targets and sensing.
        algorithm: A key of :data:`RUNNERS`.
        h: Layers of the local algorithm (``local``, ``p2p``).
        epsilon: Grid step of the local algorithm.
        seed: Seeds the scenario (start positions, target motion, measurement noise) and,
            separately, the ``random`` solver.
        endpoint: ``p2p``: where the fleet's router listens (None: a free loopback port).
    """

    scenario: TrackScenario = field(default_factory=TrackScenario)
    algorithm: str = "local"
    h: int = 2
    epsilon: float = 0.1
    seed: int = 0
    endpoint: str | None = None

    def __post_init__(self) -> None:
        if self.algorithm not in RUNNERS:
            raise TrackingRunError(
                f"algorithm must be one of {', '.join(RUNNERS)}, got {self.algorithm!r}"
            )


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackRun:
    """The steps of a run (fewer than asked for if it was stopped) and how it was set up."""

    config: TrackConfig
    steps: tuple[StepRecord, ...]

    @property
    def completed(self) -> bool:
        """Whether every step of the scenario ran."""
        return len(self.steps) == self.config.scenario.steps

    def rows(self) -> list[dict[str, Any]]:
        """``steps.csv``: one row per step, the fields of :class:`StepRecord` in order."""
        return [dataclasses.asdict(s) for s in self.steps]

    def to_dict(self) -> dict[str, Any]:
        """``summary.json`` (field names are interface): the setup, then per-step statistics.

        Raises:
            TrackingRunError: the run has no step to summarise.
        """
        if not self.steps:
            raise TrackingRunError("the run was stopped before its first step")
        cfg, sc = self.config, self.config.scenario
        tracked = [s.tracked for s in self.steps]
        return {
            "algorithm": cfg.algorithm,
            "robots": sc.robots,
            "targets": sc.targets,
            "steps": sc.steps,
            "motion": sc.motion,
            "fov": sc.fov,
            "seed": cfg.seed,
            "h": cfg.h,
            "tracked_mean": statistics.fmean(tracked),
            "tracked_min": min(tracked),
            "tracked_max": max(tracked),
            "solve_time_s_mean": statistics.fmean(s.solve_time_s for s in self.steps),
            "rounds_per_step": max(s.rounds for s in self.steps),
            "bytes_sent_per_step": statistics.fmean(s.bytes_sent for s in self.steps),
        }


def run_track(
    config: TrackConfig,
    stop: threading.Event | None = None,
    *,
    on_step: Callable[[StepView], None] | None = None,
) -> TrackRun:
    """Run ``config``'s scenario with its runner; setting ``stop`` ends it after a step.

    ``on_step`` is told where the MAVs and targets are after each step.

    Raises:
        TrackingRunError: the p2p fleet failed a step.
        TrackingError: a solver parameter is invalid (e.g. ``h`` < 1 for ``local``).
        ProtocolError: the p2p fleet's sessions could not be opened.
    """
    rng = np.random.default_rng(config.seed)
    options = RunnerOptions(
        solver=SolverOptions(h=config.h, epsilon=config.epsilon, seed=config.seed),
        robot_ids=tuple(range(config.scenario.robots)),
        endpoint=config.endpoint,
    )
    with RUNNERS[config.algorithm](options) as solver:
        steps = run_scenario(config.scenario, solver, rng, stop=stop, on_step=on_step)
    return TrackRun(config=config, steps=tuple(steps))
