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

import dataclasses
import logging
import multiprocessing
import os
import statistics
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from coordinator.allocation import ALLOCATORS, Allocator, IncrementalAllocator, IpAllocator
from coordinator.services.exploration import IterationInfo
from experiments.errors import ExperimentError
from sims.explore import ExploreRun, scenario_truth
from sims.fleet import ExploreScenario, run_in_process, scenario_world
from sims.worlds import elevated_world_names, world_names

__all__ = [
    "VARIANTS",
    "AllocationConfig",
    "IterationRow",
    "RunOutcome",
    "RunRow",
    "RunSpec",
    "allocator_names",
    "parse_counts",
    "run_experiment",
    "run_one",
]

log = logging.getLogger(__name__)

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


@dataclass(frozen=True, slots=True, kw_only=True)
class RunRow:
    """One run: the CSV row (times are the medians over the run's iterations).

    ``agent_distances_m`` is ``id=metres`` per agent, ``;``-separated. ``stopped`` is why a
    run that is not ``completed`` ended: ``"max_iterations"``, ``"unallottable"`` (goals left
    that no allotment could take), ``"ended"`` (the coordinator
    stopped without finishing, e.g. its agents left) or ``"error"`` (the run failed: the
    numbers are zeros and ``error`` says why). ``warnings`` counts the WARNING records
    logged during the run and ``first_warning`` is the first (logger: message).
    """

    world: str
    ugvs: int
    mavs: int
    agents: int
    allocator: str
    seed: int
    completed: bool
    iterations: int
    total_distance_m: float
    distance_per_agent_m: float
    ugv_distance_m: float
    mav_distance_m: float
    agent_distances_m: str
    coverage_floor: float | None
    coverage_elevated: float | None
    coverage_total: float | None
    iteration_time_median_s: float
    planning_time_median_s: float
    allocation_time_median_s: float
    ip_build_time_median_s: float
    ip_solve_time_median_s: float
    wall_time_s: float
    warnings: int
    stopped: str
    error: str = ""
    first_warning: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class IterationRow:
    """One iteration of one run: Fig. 4(g)'s time against the number of frontiers.

    ``frontiers`` is the number of floor frontiers (clusters of frontier cells) the
    coordinator saw in that iteration; the allocator's times are its model build and solve.
    """

    world: str
    ugvs: int
    mavs: int
    agents: int
    allocator: str
    seed: int
    iteration: int
    frontiers: int
    allocation_time_s: float
    ip_build_time_s: float
    ip_solve_time_s: float
    planning_time_s: float
    iteration_time_s: float


@dataclass(frozen=True, slots=True, kw_only=True)
class RunOutcome:
    """What a worker sends back for one run."""

    row: RunRow
    iterations: tuple[IterationRow, ...]


class _Warnings(logging.Handler):
    """Counts WARNING-or-worse records and keeps the first message."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.count = 0
        self.first: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.count += 1
        if not self.first:
            self.first.append(f"{record.name}: {record.getMessage()}")


@contextmanager
def _registered(name: str) -> Iterator[None]:
    """Enter a :data:`VARIANTS` allocator in the registry for one run (the fleet builds its
    allocator by name); the registry's own names are left alone."""
    if name in ALLOCATORS or name not in VARIANTS:
        yield
        return
    ALLOCATORS[name] = VARIANTS[name]
    try:
        yield
    finally:
        del ALLOCATORS[name]


def _explore(scenario: ExploreScenario) -> tuple[ExploreRun, list[IterationInfo]]:
    """Run in this process, keeping each iteration's progress, measured as
    sims.explore.explore measures (:func:`sims.explore.scenario_truth`)."""
    truth, surface = scenario_truth(scenario)
    infos: list[IterationInfo] = []
    result = run_in_process(scenario, progress=infos.append)
    return ExploreRun(scenario=scenario, result=result, truth=truth, surface=surface), infos


def _median(values: Sequence[float]) -> float:
    """The median, 0 for none (as summary.json's statistics)."""
    return float(statistics.median(values)) if values else 0.0


def _failed(spec: RunSpec, error: str, warnings: int) -> RunRow:
    return RunRow(
        world=spec.world,
        ugvs=spec.ugvs,
        mavs=spec.mavs,
        agents=spec.ugvs + spec.mavs,
        allocator=spec.allocator,
        seed=spec.seed,
        completed=False,
        iterations=0,
        total_distance_m=0.0,
        distance_per_agent_m=0.0,
        ugv_distance_m=0.0,
        mav_distance_m=0.0,
        agent_distances_m="",
        coverage_floor=None,
        coverage_elevated=None,
        coverage_total=None,
        iteration_time_median_s=0.0,
        planning_time_median_s=0.0,
        allocation_time_median_s=0.0,
        ip_build_time_median_s=0.0,
        ip_solve_time_median_s=0.0,
        wall_time_s=0.0,
        warnings=warnings,
        stopped="error",
        error=error,
    )


def _describe(exc: BaseException) -> str:
    """``Type: message (at file:line in function)`` of the innermost frame that raised."""
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno} in {frames[-1].name})"
    return f"{type(exc).__name__}: {exc}{where if frames else ''}"


def _stopped(completed: bool, iterations: int, max_iterations: int, goals_left: int) -> str:
    if completed:
        return ""
    if goals_left:
        return "unallottable"  # goals left that no allotment can take (summary.json's word)
    return "max_iterations" if iterations >= max_iterations else "ended"


def run_one(spec: RunSpec) -> RunOutcome:
    """Run one exploration (in this process) and measure it; a failed run is a row with
    ``error`` set, so one bad run does not end a sweep."""
    counter = _Warnings()
    root = logging.getLogger()
    root.addHandler(counter)
    try:
        with _registered(spec.allocator):
            run, infos = _explore(spec.scenario())
    except Exception as exc:  # any failure of one run is that run's result
        # A sweep is hours of runs: a run that fails (a bad world, a fleet that did not
        # start, or a bug the run uncovers) becomes a row saying what failed where, and the
        # sweep goes on; the caller's report lists failed rows.
        failed = dataclasses.replace(
            _failed(spec, _describe(exc), counter.count),
            first_warning=counter.first[0] if counter.first else "",
        )
        log.warning("%s: run failed", spec, exc_info=True)
        return RunOutcome(row=failed, iterations=())
    finally:
        root.removeHandler(counter)
    res = run.result
    agents = sorted(res.agents.values(), key=lambda r: r.agent_id)
    summary = run.summary()
    coverage = summary["coverage"]
    alloc = [b + s for b, s in zip(res.build_times_s, res.solve_times_s, strict=False)]
    total = sum(r.distance_m for r in agents)
    agent_count = spec.ugvs + spec.mavs
    row = RunRow(
        world=spec.world,
        ugvs=spec.ugvs,
        mavs=spec.mavs,
        agents=agent_count,
        allocator=spec.allocator,
        seed=spec.seed,
        completed=res.completed,
        iterations=res.iterations,
        total_distance_m=round(total, 6),
        distance_per_agent_m=round(total / agent_count, 6),
        ugv_distance_m=round(float(sum(r.distance_m for r in agents if r.kind != "mav")), 6),
        mav_distance_m=round(float(sum(r.distance_m for r in agents if r.kind == "mav")), 6),
        agent_distances_m=";".join(f"{r.agent_id}={r.distance_m:.3f}" for r in agents),
        coverage_floor=coverage["floor"],
        coverage_elevated=coverage["elevated"],
        coverage_total=coverage["total"],
        iteration_time_median_s=_median(res.iteration_times_s),
        planning_time_median_s=_median(res.allocation_times_s),
        allocation_time_median_s=_median(alloc),
        ip_build_time_median_s=_median(res.build_times_s),
        ip_solve_time_median_s=_median(res.solve_times_s),
        wall_time_s=res.wall_time_s,
        warnings=counter.count,
        stopped=_stopped(res.completed, res.iterations, spec.max_iterations, res.goals_left),
        first_warning=counter.first[0] if counter.first else "",
    )
    # The planner runs once more than ``progress`` is called (the last plan finds nothing
    # left, or nothing allottable): entry k of the time lists is iteration k's plan.
    its = tuple(
        IterationRow(
            world=spec.world,
            ugvs=spec.ugvs,
            mavs=spec.mavs,
            agents=agent_count,
            allocator=spec.allocator,
            seed=spec.seed,
            iteration=info.iteration,
            frontiers=info.frontiers,
            allocation_time_s=alloc[k],
            ip_build_time_s=res.build_times_s[k],
            ip_solve_time_s=res.solve_times_s[k],
            planning_time_s=res.allocation_times_s[k],
            iteration_time_s=res.iteration_times_s[k],
        )
        for k, info in enumerate(infos)
        if k < min(len(alloc), len(res.iteration_times_s))
    )
    return RunOutcome(row=row, iterations=its)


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
