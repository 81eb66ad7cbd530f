"""Thesis Fig. 2.3 and Table 2.1: watchman cost and solve time on random instances.

Budhiraja 2017, §2.5. Fig. 2.3: (a) optimal total tour length with 10 targets against the
number of robots, (b) with 3 robots against the number of targets, (c)-(d) the solve times.
Table 2.1: solve time by method at ``|V| = 20, |X| = 10``.

Instances come from ``coordinator.watchman.random_problem`` (§2.5: targets and robot depots
drawn uniformly in free space, viewpoints a uniform grid). One problem is drawn per seed
with the largest target and depot counts of the run; a smaller setting uses the first
``k`` targets and the first ``m`` depots. The settings of one seed are therefore nested,
which makes the comparisons across robots and targets paired (the thesis draws every trial
afresh): adding a target never shortens the optimum, and adding a robot lengthens it by at
most the cost of that robot's empty route.

Methods (Table 2.1) are solvers of the registry (``coordinator.watchman.SOLVERS``): the
exact MILP and the OR-Tools heuristic on the GTSP, and the Noon–Bean route (thesis §2.4
steps 3-5, ``NoonBeanSolver``) with the same two solvers on its ATSP. Summaries and the
thesis's numbers live in ``watchman_summary`` and ``watchman_reference``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from coordinator.watchman import (
    SOLVERS,
    DepotMode,
    GtspInstance,
    GtspSolution,
    InspectionProblem,
    SolverFactory,
    check_solution,
    random_problem,
    reduce_to_gtsp,
)
from coordinator.watchman.noon_bean_solver import noon_bean
from experiments.errors import ExperimentError

__all__ = [
    "QUICK",
    "ExperimentConfig",
    "Method",
    "MethodRow",
    "SweepRow",
    "grid_shape",
    "problem_for_seed",
    "run_sweeps",
    "run_table",
    "table_methods",
]

Progress = Callable[[str], None]


def grid_shape(viewpoints: int) -> tuple[int, int]:
    """The ``nx x ny`` viewpoint grid (``nx >= ny >= 3``, closest to square) of a count."""
    shapes = [(viewpoints // ny, ny) for ny in range(3, math.isqrt(viewpoints) + 1)]
    shapes = [(nx, ny) for nx, ny in shapes if nx * ny == viewpoints]
    if not shapes:
        raise ExperimentError(
            f"viewpoints must be a product nx * ny with nx, ny >= 3 (9, 12, 15, 16, 20, ...), "
            f"got {viewpoints}"
        )
    return shapes[-1]


@dataclass(frozen=True, slots=True, kw_only=True)
class ExperimentConfig:
    """What to solve and with which limits.

    Attributes:
        seeds: random instances per setting (seeds ``0..seeds-1``).
        robots: robot counts of Fig. 2.3(a) and (c).
        targets: target counts of Fig. 2.3(b) and (d).
        viewpoints: candidate viewpoints ``|V|`` (a grid, see :func:`grid_shape`).
        fixed_targets: targets in the robot sweep and in Table 2.1 (thesis: 10).
        fixed_robots: robots in the target sweep (thesis: 3).
        table_robots: robots in Table 2.1 (1: a single-robot "representative problem").
        depots: depot scenario of every instance (thesis §2.4).
        time_limit_s: limit of every exact solve.
        heuristic_s: search time of every OR-Tools solve.
        range_m: camera range of the generated problems.
    """

    seeds: int = 5
    robots: tuple[int, ...] = (1, 2, 3, 4)
    targets: tuple[int, ...] = (5, 10, 15, 20)
    viewpoints: int = 20
    fixed_targets: int = 10
    fixed_robots: int = 3
    table_robots: int = 1
    depots: DepotMode = DepotMode.INTERCHANGEABLE
    time_limit_s: float = 30.0
    heuristic_s: float = 2.0
    range_m: float = 2.0

    def __post_init__(self) -> None:
        if self.seeds < 1:
            raise ExperimentError(f"seeds must be >= 1, got {self.seeds}")
        if not self.robots or min(self.robots) < 1 or min(self.fixed_robots, self.table_robots) < 1:
            raise ExperimentError("robot counts must be >= 1 (and give at least one for the sweep)")
        if not self.targets or min(self.targets) < 1 or self.fixed_targets < 1:
            raise ExperimentError(
                "target counts must be >= 1 (and give at least one for the sweep)"
            )
        grid_shape(self.viewpoints)
        for name in ("time_limit_s", "heuristic_s", "range_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ExperimentError(f"{name} must be a finite number > 0, got {value}")
        if self.depots is DepotMode.OWN and self.table_robots > 1:
            raise ExperimentError(
                "the Noon–Bean reduction of Table 2.1 cannot bind robots to their own depots; "
                "use table_robots=1 or another depot mode"
            )

    @property
    def max_robots(self) -> int:
        """Depots to draw per instance."""
        return max(*self.robots, self.fixed_robots, self.table_robots)

    @property
    def max_targets(self) -> int:
        """Targets to draw per instance."""
        return max(*self.targets, self.fixed_targets)


#: A smoke run of a few seconds per setting (``--quick``).
QUICK = ExperimentConfig(
    seeds=2,
    robots=(1, 2),
    targets=(2, 4),
    viewpoints=9,
    fixed_targets=3,
    fixed_robots=2,
    time_limit_s=10.0,
    heuristic_s=0.3,
)


def problem_for_seed(cfg: ExperimentConfig, seed: int) -> InspectionProblem:
    """The seed's instance with ``cfg.max_targets`` targets and ``cfg.max_robots`` depots."""
    nx, ny = grid_shape(cfg.viewpoints)
    return random_problem(
        np.random.default_rng(seed),
        nx=nx,
        ny=ny,
        targets=cfg.max_targets,
        depots=cfg.max_robots,
        range_m=cfg.range_m,
    )


def _first_targets(problem: InspectionProblem, k: int) -> InspectionProblem:
    return dataclasses.replace(problem, targets=problem.targets[:k])


@dataclass(frozen=True, slots=True, kw_only=True)
class Method:
    """A solver of the registry under a table label, with its time limit.

    Attributes:
        name: label in tables and plots.
        factory: builds the solver (a value of ``SOLVERS`` or a composition of them).
        time_limit_s: the solver's time limit.
    """

    name: str
    factory: SolverFactory
    time_limit_s: float

    def solve(self, instance: GtspInstance) -> GtspSolution:
        """Feasible routes for ``instance`` (checked) and the evidence about them."""
        sol = self.factory(self.time_limit_s, instance.n).solve(instance)
        check_solution(instance, sol.routes, sol.finishes)
        return sol


def _exact(cfg: ExperimentConfig) -> Method:
    return Method(name="exact-milp", factory=SOLVERS["exact"], time_limit_s=cfg.time_limit_s)


def _heuristic(cfg: ExperimentConfig) -> Method:
    return Method(name="ortools", factory=SOLVERS["heuristic"], time_limit_s=cfg.heuristic_s)


def table_methods(cfg: ExperimentConfig) -> tuple[Method, ...]:
    """The four methods of our Table 2.1: two solvers, on the GTSP and on its ATSP."""
    exact, heuristic = SOLVERS["exact"], SOLVERS["heuristic"]
    return (
        _exact(cfg),
        _heuristic(cfg),
        Method(name="noon-bean+milp", factory=noon_bean(exact), time_limit_s=cfg.time_limit_s),
        Method(
            name="noon-bean+ortools", factory=noon_bean(heuristic), time_limit_s=cfg.heuristic_s
        ),
    )


def _idle(instance: GtspInstance, sol: GtspSolution) -> tuple[int, float]:
    """Number of empty routes and their total start-to-finish length."""
    depots = instance.depots
    if depots is None:
        return 0, 0.0
    idle = [r for r, route in enumerate(sol.routes) if not route]
    return len(idle), float(sum(depots.direct[r, sol.finishes[r]] for r in idle))


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepRow:
    """One instance of Fig. 2.3: exact and heuristic on the same GTSP.

    ``empty_route_cost`` is the length robot ``m`` travels if it stays idle (its start to
    its finish depot); the optimum with ``m`` robots is at most the optimum with ``m - 1``
    plus this. ``exact_idle_length`` is what the idle robots of the exact solution travel.
    """

    sweep: str
    seed: int
    robots: int
    targets: int
    viewpoints: int
    gtsp_vertices: int
    exact_cost: float
    exact_time_s: float
    exact_proven: bool
    exact_gap: float
    exact_idle_robots: int
    exact_idle_length: float
    heuristic_cost: float
    heuristic_time_s: float
    empty_route_cost: float


@dataclass(frozen=True, slots=True, kw_only=True)
class MethodRow:
    """One method on one instance of Table 2.1."""

    seed: int
    method: str
    robots: int
    targets: int
    viewpoints: int
    nodes: int
    cost: float
    time_s: float
    proven_optimal: bool
    lower_bound: float
    rounding_error_bound: float


def _timed(method: Method, instance: GtspInstance) -> tuple[GtspSolution, float]:
    """The method's solution and its wall time, reduction and decoding included."""
    t0 = time.perf_counter()
    sol = method.solve(instance)
    return sol, time.perf_counter() - t0


def _empty_route_cost(instance: GtspInstance, robot: int) -> float:
    """Length of ``robot``'s empty route, from its start to its own finish depot."""
    depots = instance.depots
    return 0.0 if depots is None else float(depots.direct[robot, robot])


def run_sweeps(cfg: ExperimentConfig, progress: Progress | None = None) -> list[SweepRow]:
    """Fig. 2.3: the robot sweep (``fixed_targets``) and the target sweep (``fixed_robots``)."""
    exact, heur = _exact(cfg), _heuristic(cfg)
    settings = [("robots", m, cfg.fixed_targets) for m in cfg.robots]
    settings += [("targets", cfg.fixed_robots, k) for k in cfg.targets]
    rows: list[SweepRow] = []
    for seed in range(cfg.seeds):
        problem = problem_for_seed(cfg, seed)
        done: dict[tuple[int, int], SweepRow] = {}
        for sweep, m, k in settings:
            if (m, k) not in done:
                inst = reduce_to_gtsp(_first_targets(problem, k), m, cfg.depots).instance
                (e, e_time), (h, h_time) = _timed(exact, inst), _timed(heur, inst)
                idle, idle_length = _idle(inst, e)
                done[(m, k)] = SweepRow(
                    sweep=sweep,
                    seed=seed,
                    robots=m,
                    targets=k,
                    viewpoints=cfg.viewpoints,
                    gtsp_vertices=inst.n,
                    exact_cost=e.cost,
                    exact_time_s=e_time,
                    exact_proven=e.proven_optimal,
                    exact_gap=e.gap,
                    exact_idle_robots=idle,
                    exact_idle_length=idle_length,
                    heuristic_cost=h.cost,
                    heuristic_time_s=h_time,
                    empty_route_cost=_empty_route_cost(inst, m - 1),
                )
                if progress is not None:
                    progress(
                        f"seed {seed} m={m} |X|={k}: exact {e.cost:.3f} in {e_time:.2f} s"
                        f"{'' if e.proven_optimal else ' (not proven)'}, heuristic {h.cost:.3f}"
                    )
            rows.append(dataclasses.replace(done[(m, k)], sweep=sweep))
    return rows


def run_table(
    cfg: ExperimentConfig,
    methods: Sequence[Method] | None = None,
    progress: Progress | None = None,
) -> list[MethodRow]:
    """Table 2.1: every method on ``table_robots`` robots, ``fixed_targets`` targets."""
    chosen = table_methods(cfg) if methods is None else tuple(methods)
    rows: list[MethodRow] = []
    for seed in range(cfg.seeds):
        problem = _first_targets(problem_for_seed(cfg, seed), cfg.fixed_targets)
        inst = reduce_to_gtsp(problem, cfg.table_robots, cfg.depots).instance
        for method in chosen:
            r, time_s = _timed(method, inst)
            rows.append(
                MethodRow(
                    seed=seed,
                    method=method.name,
                    robots=cfg.table_robots,
                    targets=cfg.fixed_targets,
                    viewpoints=cfg.viewpoints,
                    nodes=r.nodes,
                    cost=r.cost,
                    time_s=time_s,
                    proven_optimal=r.proven_optimal,
                    lower_bound=r.lower_bound,
                    rounding_error_bound=r.rounding_error_bound,
                )
            )
            if progress is not None:
                proof = "proven" if r.proven_optimal else f"gap {100 * r.gap:.1f}%"
                if not r.proven_optimal and r.lower_bound <= 0:
                    proof = "no bound"
                progress(f"seed {seed} {method.name}: {r.cost:.3f} in {time_s:.2f} s, {proof}")
    return rows
