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

Methods (Table 2.1): the exact MILP and the OR-Tools heuristic on the GTSP, and the
Noon–Bean route (thesis §2.4 steps 3-5: ``build_atsp``), whose ATSP is solved as a closed
GTSP with one singleton cluster per node, by the same two solvers, and decoded back.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import statistics
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from coordinator.watchman import (
    DepotMode,
    GtspInstance,
    InspectionProblem,
    check_solution,
    make_solver,
    random_problem,
    reduce_to_gtsp,
    route_cost,
)
from coordinator.watchman.noon_bean_solver import solve_through_atsp
from sims.errors import SimError

__all__ = [
    "THESIS_TABLE_2_1",
    "DirectMethod",
    "ExperimentConfig",
    "Method",
    "MethodResult",
    "MethodRow",
    "NoonBeanMethod",
    "SweepRow",
    "as_dicts",
    "grid_shape",
    "problem_for_seed",
    "run_sweeps",
    "run_table",
    "summarise_sweeps",
    "summarise_table",
    "table_methods",
    "write_rows",
]

Progress = Callable[[str], None]

#: Thesis Table 2.1 (|V| = 20, |X| = 10): (reduction, solver, time in s).
THESIS_TABLE_2_1: tuple[tuple[str, str, float], ...] = (
    ("Lien-Ma", "Concorde (DFS)", 159.97),
    ("Lien-Ma", "Concorde (BFS)", 225.0),
    ("-", "MATLAB ILP", 40.0),
    ("Noon-Bean", "Concorde (BFS)", 2.7),
)

#: The thesis row each of our methods corresponds to (same reduction, other solver).
THESIS_COUNTERPART: dict[str, str] = {
    "exact-milp": "MATLAB ILP (40 s)",
    "ortools": "-",
    "noon-bean+milp": "Noon-Bean + Concorde (BFS) (2.7 s)",
    "noon-bean+ortools": "Noon-Bean + Concorde (BFS) (2.7 s)",
}

# Integer units per metre of the Noon–Bean ATSP: 0.1 mm, so a 60-node tour is within
# 6 mm of its real length (``AtspReduction.rounding_error_bound``).
ATSP_SCALE = 1e4


def grid_shape(viewpoints: int) -> tuple[int, int]:
    """The ``nx x ny`` viewpoint grid (``nx >= ny >= 3``, closest to square) of a count."""
    shapes = [(viewpoints // ny, ny) for ny in range(3, math.isqrt(viewpoints) + 1)]
    shapes = [(nx, ny) for nx, ny in shapes if nx * ny == viewpoints]
    if not shapes:
        raise SimError(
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
            raise SimError(f"seeds must be >= 1, got {self.seeds}")
        if not self.robots or min(self.robots) < 1 or min(self.fixed_robots, self.table_robots) < 1:
            raise SimError("robot counts must be >= 1 (and give at least one for the sweep)")
        if not self.targets or min(self.targets) < 1 or self.fixed_targets < 1:
            raise SimError("target counts must be >= 1 (and give at least one for the sweep)")
        grid_shape(self.viewpoints)
        for name in ("time_limit_s", "heuristic_s", "range_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise SimError(f"{name} must be a finite number > 0, got {value}")
        if self.depots is DepotMode.OWN and self.table_robots > 1:
            raise SimError(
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
class MethodResult:
    """A method's answer on one GTSP, in the GTSP's length units.

    Attributes:
        cost: total length of the decoded routes.
        time_s: wall time including any reduction and decoding.
        proven_optimal: the solver proved its (possibly reduced) problem optimal.
        lower_bound: proven lower bound on the GTSP optimum (0 if none).
        rounding_error_bound: worst-case effect of integer scaling on optimality.
        nodes: size of the problem the solver saw (GTSP vertices or ATSP nodes).
        idle_robots: robots whose route is empty.
        idle_length: length travelled by the idle robots (start to finish depot).
    """

    cost: float
    time_s: float
    proven_optimal: bool
    lower_bound: float
    rounding_error_bound: float
    nodes: int
    idle_robots: int
    idle_length: float


def _idle(
    instance: GtspInstance, routes: Sequence[Sequence[int]], finishes: Sequence[int]
) -> tuple[int, float]:
    """Number of empty routes and their total start-to-finish length."""
    if instance.direct_cost is None:
        return 0, 0.0
    idle = [r for r, route in enumerate(routes) if not route]
    return len(idle), float(sum(instance.direct_cost[r, finishes[r]] for r in idle))


class Method(Protocol):
    """A way of solving a watchman GTSP, timed end to end."""

    @property
    def name(self) -> str:
        """Label in tables and plots."""
        ...

    def solve(self, instance: GtspInstance) -> MethodResult:
        """Feasible routes for ``instance`` and the evidence about them."""
        ...


@dataclass(frozen=True, slots=True, kw_only=True)
class DirectMethod:
    """A tandem GTSP solver (``make_solver`` kind ``"exact"`` or ``"heuristic"``)."""

    name: str
    kind: str
    time_limit_s: float

    def solve(self, instance: GtspInstance) -> MethodResult:
        """Solve the GTSP itself."""
        t0 = time.perf_counter()
        sol = make_solver(self.kind, self.time_limit_s, instance.n).solve(instance)
        check_solution(instance, sol.routes, sol.finishes)
        idle, idle_length = _idle(instance, sol.routes, sol.finishes)
        return MethodResult(
            cost=sol.cost,
            time_s=time.perf_counter() - t0,
            proven_optimal=sol.proven_optimal,
            lower_bound=sol.lower_bound,
            rounding_error_bound=sol.rounding_error_bound,
            nodes=instance.n,
            idle_robots=idle,
            idle_length=idle_length,
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class NoonBeanMethod:
    """Thesis §2.4 steps 3-5: GTSP -> ATSP (``build_atsp``), solve, ``decode_tour``.

    The ATSP is handed to a tandem solver as a closed GTSP whose clusters are the single
    nodes (visit each exactly once), i.e. as an asymmetric TSP.
    """

    name: str
    kind: str
    time_limit_s: float
    scale: float = ATSP_SCALE

    def solve(self, instance: GtspInstance) -> MethodResult:
        """Reduce, solve the ATSP, map the tour back to routes."""
        t0 = time.perf_counter()
        run = solve_through_atsp(
            instance,
            lambda size: make_solver(self.kind, self.time_limit_s, size),
            scale=self.scale,
        )
        idle, idle_length = _idle(instance, run.routes, run.finishes)
        return MethodResult(
            cost=route_cost(instance, run.routes, run.finishes),
            time_s=time.perf_counter() - t0,
            proven_optimal=run.atsp.proven_optimal,
            lower_bound=run.length_lower_bound(),
            rounding_error_bound=run.reduction.rounding_error_bound,
            nodes=run.reduction.cost.shape[0],
            idle_robots=idle,
            idle_length=idle_length,
        )


def table_methods(cfg: ExperimentConfig) -> tuple[Method, ...]:
    """The four methods of our Table 2.1."""
    return (
        DirectMethod(name="exact-milp", kind="exact", time_limit_s=cfg.time_limit_s),
        DirectMethod(name="ortools", kind="heuristic", time_limit_s=cfg.heuristic_s),
        NoonBeanMethod(name="noon-bean+milp", kind="exact", time_limit_s=cfg.time_limit_s),
        NoonBeanMethod(name="noon-bean+ortools", kind="heuristic", time_limit_s=cfg.heuristic_s),
    )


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


def _gap(r: MethodResult) -> float:
    if r.proven_optimal or r.cost <= 0:
        return 0.0
    return max(0.0, (r.cost - r.lower_bound) / r.cost)


def run_sweeps(cfg: ExperimentConfig, progress: Progress | None = None) -> list[SweepRow]:
    """Fig. 2.3: the robot sweep (``fixed_targets``) and the target sweep (``fixed_robots``)."""
    exact = DirectMethod(name="exact-milp", kind="exact", time_limit_s=cfg.time_limit_s)
    heur = DirectMethod(name="ortools", kind="heuristic", time_limit_s=cfg.heuristic_s)
    settings = [("robots", m, cfg.fixed_targets) for m in cfg.robots]
    settings += [("targets", cfg.fixed_robots, k) for k in cfg.targets]
    rows: list[SweepRow] = []
    for seed in range(cfg.seeds):
        problem = problem_for_seed(cfg, seed)
        done: dict[tuple[int, int], SweepRow] = {}
        for sweep, m, k in settings:
            if (m, k) not in done:
                inst = reduce_to_gtsp(_first_targets(problem, k), m, cfg.depots).instance
                e, h = exact.solve(inst), heur.solve(inst)
                assert inst.direct_cost is not None  # watchman GTSPs have depots
                done[(m, k)] = SweepRow(
                    sweep=sweep,
                    seed=seed,
                    robots=m,
                    targets=k,
                    viewpoints=cfg.viewpoints,
                    gtsp_vertices=inst.n,
                    exact_cost=e.cost,
                    exact_time_s=e.time_s,
                    exact_proven=e.proven_optimal,
                    exact_gap=_gap(e),
                    exact_idle_robots=e.idle_robots,
                    exact_idle_length=e.idle_length,
                    heuristic_cost=h.cost,
                    heuristic_time_s=h.time_s,
                    empty_route_cost=float(inst.direct_cost[m - 1, m - 1]),
                )
                if progress is not None:
                    progress(
                        f"seed {seed} m={m} |X|={k}: exact {e.cost:.3f} in {e.time_s:.2f} s"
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
            r = method.solve(inst)
            rows.append(
                MethodRow(
                    seed=seed,
                    method=method.name,
                    robots=cfg.table_robots,
                    targets=cfg.fixed_targets,
                    viewpoints=cfg.viewpoints,
                    nodes=r.nodes,
                    cost=r.cost,
                    time_s=r.time_s,
                    proven_optimal=r.proven_optimal,
                    lower_bound=r.lower_bound,
                    rounding_error_bound=r.rounding_error_bound,
                )
            )
            if progress is not None:
                proof = "proven" if r.proven_optimal else f"gap {100 * _gap(r):.1f}%"
                if not r.proven_optimal and r.lower_bound <= 0:
                    proof = "no bound"
                progress(f"seed {seed} {method.name}: {r.cost:.3f} in {r.time_s:.2f} s, {proof}")
    return rows


def _stats(prefix: str, values: Sequence[float]) -> dict[str, float]:
    return {
        f"{prefix}_mean": statistics.fmean(values),
        f"{prefix}_min": min(values),
        f"{prefix}_max": max(values),
    }


def summarise_sweeps(rows: Iterable[SweepRow]) -> list[dict[str, object]]:
    """Mean, min and max over seeds per (sweep, robots, targets)."""
    groups: dict[tuple[str, int, int], list[SweepRow]] = {}
    for r in rows:
        groups.setdefault((r.sweep, r.robots, r.targets), []).append(r)
    out: list[dict[str, object]] = []
    for (sweep, m, k), grp in groups.items():
        row: dict[str, object] = {"sweep": sweep, "robots": m, "targets": k, "trials": len(grp)}
        row.update(_stats("exact_cost", [r.exact_cost for r in grp]))
        row.update(_stats("exact_time_s", [r.exact_time_s for r in grp]))
        row.update(_stats("heuristic_cost", [r.heuristic_cost for r in grp]))
        row["exact_proven"] = sum(r.exact_proven for r in grp)
        row["heuristic_optimal"] = sum(
            r.heuristic_cost <= r.exact_cost * (1 + 1e-6) for r in grp if r.exact_proven
        )
        out.append(row)
    return out


def summarise_table(rows: Iterable[MethodRow]) -> list[dict[str, object]]:
    """Per method: time mean/min/max, proven count, worst excess over the exact optimum."""
    rows = list(rows)
    best = {r.seed: r.cost for r in rows if r.method == "exact-milp" and r.proven_optimal}
    groups: dict[str, list[MethodRow]] = {}
    for r in rows:
        groups.setdefault(r.method, []).append(r)
    out: list[dict[str, object]] = []
    for method, grp in groups.items():
        row: dict[str, object] = {"method": method, "trials": len(grp)}
        row.update(_stats("nodes", [float(r.nodes) for r in grp]))
        row.update(_stats("time_s", [r.time_s for r in grp]))
        row.update(_stats("cost", [r.cost for r in grp]))
        row["proven"] = sum(r.proven_optimal for r in grp)
        excess = [r.cost / best[r.seed] - 1 for r in grp if r.seed in best and best[r.seed] > 0]
        row["max_excess_over_optimum"] = max(excess) if excess else math.nan
        row["thesis_counterpart"] = THESIS_COUNTERPART.get(method, "-")
        out.append(row)
    return out


def write_rows(path: Path, rows: Sequence[Mapping[str, object]]) -> None:
    """Write dict rows as CSV (header from the first row); creates the folder."""
    if not rows:
        raise SimError(f"no rows to write to {path}")
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def as_dicts(rows: Iterable[SweepRow | MethodRow]) -> list[dict[str, object]]:
    """Dataclass rows as dicts (CSV order = field order)."""
    return [asdict(r) for r in rows]
