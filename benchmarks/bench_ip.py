"""IP allocation benchmark: time per iteration at 8 agents and 100 frontier clusters.

Run: python benchmarks/bench_ip.py [--instances N] [--cvxpy N]. Builds seeded random
building-like instances (a 30 m x 20 m grid with wall segments, goals and agents in the free
space, D = straight line times a detour factor, V = unknown cells, FF/CF pairs from line of
sight on the grid within 5 m, C = 1.5 m) and prints, for a homogeneous team (8 UGVs) and a
mixed one (4 UGVs + 4 MAVs, 60 UGV + 40 MAV goals):

* the ``ip`` matrix fast path: median build and solve time (target: build + solve <= 50 ms);
* the same matrix given to HiGHS as a plain MIP (its default options, no LP first), and the
  ratio;
* the cvxpy model on the same instances: median total and the cvxpy / matrix ratio;
* the incremental greedy on the same instances: median time, and the IP's objective gain.
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np
from bench_args import at_least

from coordinator.allocation import (
    AllocationProblem,
    Goal,
    IncrementalAllocator,
    IpAllocator,
    violations,
)
from coordinator.ip_matrix import solve_matrix
from coordinator.visibility import visibility_pairs

RESOLUTION_M = 0.1
SIZE = (200, 300)  # cells [iy, ix]: 20 m x 30 m


def _grid(rng: np.random.Generator) -> np.ndarray:
    blocked = np.zeros(SIZE, dtype=bool)
    blocked[[0, -1], :] = True
    blocked[:, [0, -1]] = True
    for _ in range(12):  # wall segments with a door gap
        if rng.random() < 0.5:
            iy, x0 = int(rng.integers(10, SIZE[0] - 10)), int(rng.integers(0, SIZE[1] - 80))
            blocked[iy, x0 : x0 + 80] = True
            gap = x0 + int(rng.integers(10, 60))
            blocked[iy, gap : gap + 10] = False
        else:
            ix, y0 = int(rng.integers(10, SIZE[1] - 10)), int(rng.integers(0, SIZE[0] - 60))
            blocked[y0 : y0 + 60, ix] = True
            gap = y0 + int(rng.integers(10, 40))
            blocked[gap : gap + 10, ix] = False
    return blocked


def _free_cells(rng: np.random.Generator, blocked: np.ndarray, n: int) -> np.ndarray:
    free = np.argwhere(~blocked)  # (iy, ix)
    picks = free[rng.choice(len(free), size=n, replace=False)]
    return picks[:, ::-1].copy()  # (ix, iy)


def instance(
    rng: np.random.Generator, *, n_ugv: int, n_mav: int, n_ugv_goals: int, n_mav_goals: int
) -> AllocationProblem:
    """One seeded iteration's inputs."""
    blocked = _grid(rng)
    n_goals = n_ugv_goals + n_mav_goals
    n_agents = n_ugv + n_mav
    goal_cells = _free_cells(rng, blocked, n_goals)
    agent_cells = _free_cells(rng, blocked, n_agents)
    kinds_g = ["ugv"] * n_ugv_goals + ["mav_passive", "mav_active"] * (n_mav_goals // 2)
    kinds_g += ["mav_passive"] * (n_goals - len(kinds_g))
    goals = tuple(
        Goal(
            frontier_id=j,
            cell=(int(c[0]), int(c[1])),
            xy_m=(float(c[0]) * RESOLUTION_M, float(c[1]) * RESOLUTION_M),
            kind=kinds_g[j],
        )
        for j, c in enumerate(goal_cells)
    )
    gxy = goal_cells * RESOLUTION_M
    axy = agent_cells * RESOLUTION_M
    costs = np.linalg.norm(axy[:, None] - gxy[None], axis=2) * rng.uniform(
        1.0, 1.8, (n_agents, n_goals)
    )
    costs[rng.random(costs.shape) < 0.05] = np.inf
    kinds = ("ugv",) * n_ugv + ("mav",) * n_mav
    ff, cf = visibility_pairs(
        blocked,
        resolution_m=RESOLUTION_M,
        range_m=5.0,
        goals=goals,
        kinds=kinds,
        robot_cells=[(int(c[0]), int(c[1])) for c in agent_cells],
    )
    ids = tuple(f"u{i}" for i in range(n_ugv)) + tuple(f"m{i}" for i in range(n_mav))
    states = (None,) * n_ugv + tuple("active" if i % 2 else "passive" for i in range(n_mav))
    follows = (None,) * n_ugv + tuple(ids[i % n_ugv] for i in range(n_mav))
    return AllocationProblem(
        robot_ids=ids,
        kinds=kinds,
        goals=goals,
        costs_m=costs,
        utility=rng.integers(10, 300, n_goals).astype(np.float64),
        mav_states=states,
        follows=follows,
        ff_visible=ff,
        cf_visible=cf,
        min_separation_m=1.5,
        rendezvous_m=np.linalg.norm(axy[:, None] - axy[None], axis=2),
    )


def _ms(values: list[float]) -> float:
    return statistics.median(values) * 1e3


def bench(label: str, problems: list[AllocationProblem], n_cvxpy: int) -> None:
    """Median times of matrix, cvxpy and incremental on the same problems."""
    matrix, cvx, greedy = IpAllocator(), IpAllocator(backend="cvxpy"), IncrementalAllocator()
    build, solve, total, gains, greedy_t, presolved = [], [], [], [], [], []
    for p in problems:
        got = matrix.allocate(p)
        if violations(p, got):
            raise SystemExit(f"infeasible IP allotment: {violations(p, got)}")
        build.append(got.build_time_s)
        solve.append(got.solve_time_s)
        total.append(got.build_time_s + got.solve_time_s)
        with_presolve = solve_matrix(p, presolve=True, lp_first=False)
        presolved.append(with_presolve.build_time_s + with_presolve.solve_time_s)
        if abs(with_presolve.objective - got.objective) > 1e-6 * max(1.0, abs(got.objective)):
            raise SystemExit(f"presolve {with_presolve.objective} != {got.objective}")
        g = greedy.allocate(p)
        greedy_t.append(g.build_time_s + g.solve_time_s)
        gains.append(got.objective / g.objective - 1.0 if g.objective > 0 else 0.0)
    cvx_total, matrix_same = [], []
    for p, t in zip(problems[:n_cvxpy], total[:n_cvxpy], strict=False):
        ref = cvx.allocate(p)
        cvx_total.append(ref.build_time_s + ref.solve_time_s)
        matrix_same.append(t)
        got = matrix.allocate(p)
        if abs(ref.objective - got.objective) > 1e-6 * max(1.0, abs(ref.objective)):
            raise SystemExit(f"cvxpy {ref.objective} != matrix {got.objective}")
    p0 = problems[0]
    n_ugv_goals = sum(not g.for_mav for g in p0.goals)
    print(
        f"{label}: {len(p0.robot_ids)} agents, {len(p0.goals)} goals "
        f"({n_ugv_goals} UGV, {len(p0.goals) - n_ugv_goals} MAV), {len(problems)} instances"
    )
    mb, msv, mt = _ms(build), _ms(solve), _ms(total)
    print(f"  ip (matrix)  median build {mb:6.2f} ms  solve {msv:6.2f} ms  total {mt:6.2f} ms")
    print(
        f"               max total {max(total) * 1e3:6.2f} ms; target median <= 50 ms: "
        f"{'met' if mt <= 50 else 'NOT met'}"
    )
    print(
        f"  ip (matrix, plain HiGHS MIP: presolve on, no LP first) median total "
        f"{_ms(presolved):6.2f} ms; plain / fast path = {_ms(presolved) / mt:.1f}x"
    )
    mc = _ms(cvx_total)
    print(
        f"  ip (cvxpy)   median total {mc:6.2f} ms on {len(cvx_total)} instances; "
        f"cvxpy / matrix = {mc / _ms(matrix_same):.1f}x"
    )
    print(
        f"  incremental  median total {_ms(greedy_t):6.2f} ms; ip objective above incremental: "
        f"median {statistics.median(gains) * 100:.1f}%, max {max(gains) * 100:.1f}%"
    )


def main(argv: list[str] | None = None) -> int:
    """Parse, generate, time, print."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    parser.add_argument(
        "--instances", type=at_least(1), default=30, help="seeded instances per team"
    )
    parser.add_argument(
        "--cvxpy", type=at_least(0), default=10, help="instances also solved by cvxpy"
    )
    parser.add_argument("--seed", type=at_least(0), default=0, help="generator seed")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    teams = [
        ("homogeneous (Eq. 1)", {"n_ugv": 8, "n_mav": 0, "n_ugv_goals": 100, "n_mav_goals": 0}),
        ("mixed (Eq. 6-8)", {"n_ugv": 4, "n_mav": 4, "n_ugv_goals": 60, "n_mav_goals": 40}),
    ]
    IpAllocator().allocate(instance(rng, **teams[1][1]))  # warm-up (imports, first HiGHS)
    IpAllocator(backend="cvxpy").allocate(instance(rng, **teams[1][1]))
    for label, sizes in teams:
        problems = [instance(rng, **sizes) for _ in range(args.instances)]
        bench(label, problems, args.cvxpy)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
