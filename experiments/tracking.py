"""Thesis Fig. 3.4: targets covered by optimal, local (h = 2), greedy and random.

Two sources of instances: the authors' t50 benchmark files (50 targets, degree 2/4/8,
4-20 robots; ``output_k.txt``) and fresh ones from ``coordinator.tracking.generator``
(thesis section 3.4). For every setting (targets, degree, robots) and algorithm the table
holds min, mean and max of the targets covered over the instances (the thesis uses 10).
A second experiment sweeps h: local/optimal coverage, rounds (3 h) and the share of robots
inside a robot's 3h-hop view. The authors' own results are read by ``tracking_reference``;
the pictures are drawn by ``experiments.plots.tracking``.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from coordinator.tracking.generator import random_instance
from coordinator.tracking.model import TrackingProblem
from coordinator.tracking.readers import load_problem
from coordinator.tracking.registry import SOLVERS
from coordinator.tracking.solver import SolverOptions
from coordinator.tracking.views import hop_distances, rounds_needed
from experiments.errors import ExperimentError

__all__ = [
    "CoverRow",
    "ExperimentConfig",
    "HRow",
    "cover_text",
    "h_sweep_text",
    "instances",
    "run_cover",
    "run_h_sweep",
    "summarise",
]

Source = Literal["authors", "generated"]
Progress = Callable[[str], None]


@dataclass(frozen=True, slots=True, kw_only=True)
class ExperimentConfig:
    """Which instances to solve and with what.

    Attributes:
        source: ``"authors"`` (files under ``data_dir``) or ``"generated"``.
        robots, targets, degrees: The settings (the authors' files exist for targets 50,
            degrees 2, 4, 8 and robots 4, 8, 12, 16, 20).
        instances: Instances per setting (the first k files, or k seeded draws).
        algorithms: Names from ``coordinator.tracking.SOLVERS``.
        h, epsilon: Parameters of the local algorithm.
        seed: Seeds the generator and the random baseline.
        data_dir: The authors' ``sata`` folder (holding ``t50``), for ``source="authors"``.
    """

    source: Source = "generated"
    robots: tuple[int, ...] = (4, 8, 12, 16, 20)
    targets: tuple[int, ...] = (50,)
    degrees: tuple[int, ...] = (2, 4, 8)
    instances: int = 10
    algorithms: tuple[str, ...] = ("optimal", "local", "greedy", "random")
    h: int = 2
    epsilon: float = 0.1
    seed: int = 0
    data_dir: Path | None = None

    def __post_init__(self) -> None:
        if self.source not in ("authors", "generated"):
            raise ExperimentError(f"source must be 'authors' or 'generated', got {self.source!r}")
        if not (self.robots and self.targets and self.degrees):
            raise ExperimentError("give at least one value of robots, targets and degrees")
        if min(self.robots) < 1 or min(self.targets) < 1 or min(self.degrees) < 1:
            raise ExperimentError("robots, targets and degrees must be >= 1")
        if self.instances < 1:
            raise ExperimentError(f"instances must be >= 1, got {self.instances}")
        unknown = sorted(set(self.algorithms) - set(SOLVERS))
        if unknown or not self.algorithms:
            raise ExperimentError(f"unknown algorithms {unknown}; choose from {tuple(SOLVERS)}")
        if self.h < 1 or not (math.isfinite(self.epsilon) and self.epsilon > 0):
            raise ExperimentError("h must be >= 1 and epsilon finite and > 0")
        if self.source == "authors" and self.data_dir is None:
            raise ExperimentError("source 'authors' needs data_dir (the folder holding t50)")


@dataclass(frozen=True, slots=True, kw_only=True)
class CoverRow:
    """One algorithm on one instance (a row of ``fig34_<source>.csv``).

    ``covered`` is what the algorithm covered; ``solve_time_s`` and ``rounds`` are measured
    for our algorithms, and for the authors' rows (``authors-*``) hold what the authors
    report, NaN where they report nothing (see ``tracking_reference``).
    """

    source: str
    targets: int
    degree: int
    robots: int
    instance: int
    algorithm: str
    covered: int
    solve_time_s: float
    rounds: int | float


@dataclass(frozen=True, slots=True, kw_only=True)
class HRow:
    """The local algorithm at one h on one instance, against the optimum."""

    h: int
    instance: int
    local_covered: int
    optimal_covered: int
    rounds: int
    view_share: float
    solve_time_s: float


def _authors_file(data_dir: Path, targets: int, degree: int, robots: int, k: int) -> Path:
    return (
        data_dir
        / f"t{targets}"
        / f"t{targets}d{degree}"
        / f"{robots}_{targets}_{degree}"
        / (f"output_{k}.txt")
    )


def instances(
    cfg: ExperimentConfig, targets: int, degree: int, robots: int
) -> Iterator[tuple[int, TrackingProblem]]:
    """The (1-based index, problem) pairs of one setting."""
    data_dir = cfg.data_dir
    for k in range(1, cfg.instances + 1):
        if data_dir is not None and cfg.source == "authors":
            f = _authors_file(data_dir, targets, degree, robots, k)
            if not f.is_file():
                raise ExperimentError(
                    f"no authors' instance {f.name} for {robots} robots, {targets} targets, "
                    f"degree {degree}; the benchmark has targets 50, degrees 2/4/8, "
                    "robots 4-20 and 20 instances"
                )
            yield k, load_problem(f)
        else:
            rng = np.random.default_rng([cfg.seed, targets, degree, robots, k])
            yield k, random_instance(rng, robots=robots, targets=targets, degree=float(degree))


def run_cover(cfg: ExperimentConfig, progress: Progress | None = None) -> list[CoverRow]:
    """Solve every instance of every setting with every algorithm."""
    rows: list[CoverRow] = []
    for targets in cfg.targets:
        for degree in cfg.degrees:
            for robots in cfg.robots:
                t0 = time.perf_counter()
                for k, problem in instances(cfg, targets, degree, robots):
                    for name in cfg.algorithms:
                        options = SolverOptions(
                            h=cfg.h, epsilon=cfg.epsilon, seed=cfg.seed * 1_000_003 + k
                        )
                        solver = SOLVERS[name](options)
                        sol = solver.solve(problem)
                        rows.append(
                            CoverRow(
                                source=cfg.source,
                                targets=targets,
                                degree=degree,
                                robots=robots,
                                instance=k,
                                algorithm=name,
                                covered=sol.covered,
                                solve_time_s=sol.solve_time_s,
                                rounds=sol.rounds,
                            )
                        )
                if progress is not None:
                    progress(
                        f"{cfg.source}: {targets} targets, degree {degree}, {robots} robots "
                        f"({time.perf_counter() - t0:.1f} s)"
                    )
    return rows


def summarise(rows: Sequence[CoverRow]) -> list[dict[str, float | int | str]]:
    """Min, mean and max covered per (source, targets, degree, robots, algorithm)."""
    groups: dict[tuple[str, int, int, int, str], list[int]] = {}
    for r in rows:
        groups.setdefault((r.source, r.targets, r.degree, r.robots, r.algorithm), []).append(
            r.covered
        )
    out: list[dict[str, float | int | str]] = []
    for (source, targets, degree, robots, algorithm), vals in sorted(groups.items()):
        out.append(
            {
                "source": source,
                "targets": targets,
                "degree": degree,
                "robots": robots,
                "algorithm": algorithm,
                "n": len(vals),
                "covered_min": min(vals),
                "covered_mean": statistics.fmean(vals),
                "covered_max": max(vals),
            }
        )
    return out


def run_h_sweep(
    cfg: ExperimentConfig,
    h_values: tuple[int, ...],
    *,
    targets: int,
    degree: int,
    robots: int,
    progress: Progress | None = None,
) -> list[HRow]:
    """Local coverage against the optimum, rounds and view share for each h."""
    if not h_values or min(h_values) < 1:
        raise ExperimentError("h values must be >= 1")
    rows: list[HRow] = []
    optimal = SOLVERS["optimal"](SolverOptions())
    for k, problem in instances(cfg, targets, degree, robots):
        best = optimal.solve(problem).covered
        n = len(problem.robots)
        for h in h_values:
            sol = SOLVERS["local"](SolverOptions(h=h, epsilon=cfg.epsilon)).solve(problem)
            radius = rounds_needed(h)
            share = statistics.fmean(
                len(hop_distances(problem, r.robot_id, radius)) / n for r in problem.robots
            )
            rows.append(
                HRow(
                    h=h,
                    instance=k,
                    local_covered=sol.covered,
                    optimal_covered=best,
                    rounds=sol.rounds,
                    view_share=share,
                    solve_time_s=sol.solve_time_s,
                )
            )
        if progress is not None:
            progress(f"h sweep: instance {k} done")
    return rows


def cover_text(summary: Sequence[dict[str, float | int | str]]) -> str:
    """The console table of ``summarise``'s rows."""
    lines = ["source     T  deg  R  algorithm        min   mean    max"]
    for s in summary:
        lines.append(
            f"{s['source']:<9} {s['targets']:>3} {s['degree']:>3} {s['robots']:>3}  "
            f"{s['algorithm']:<15} {s['covered_min']:>4} {float(s['covered_mean']):>6.2f} "
            f"{s['covered_max']:>6}"
        )
    return "\n".join(lines)


def h_sweep_text(rows: Sequence[HRow]) -> str:
    """One console line per h: rounds, mean local and optimal coverage, mean view share."""
    lines = []
    for h in sorted({r.h for r in rows}):
        sel = [r for r in rows if r.h == h]
        loc = sum(r.local_covered for r in sel) / len(sel)
        opt = sum(r.optimal_covered for r in sel) / len(sel)
        share = sum(r.view_share for r in sel) / len(sel)
        lines.append(
            f"h={h}: rounds {sel[0].rounds}, local {loc:.2f} / optimal {opt:.2f} "
            f"covered, view share {share:.2f}"
        )
    return "\n".join(lines)
