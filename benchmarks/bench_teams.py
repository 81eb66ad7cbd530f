"""Team formation benchmark: partition + one IP per team vs one centralized IP (issue 11).

Run: python benchmarks/bench_teams.py [--iterations N] [--oracle N]. Builds seeded iterations
of a fleet of 40 UGVs + 20 MAVs spread in clusters over a 160 m x 100 m map with wall
segments (0.25 m cells), ``--goals-per-agent`` goals near each agent (V = random unknown-cell
counts, D = straight line times a detour factor 1-1.8, 5% unreachable, FF/CF pairs from line
of sight within 5 m, C = 1.5 m), and times per iteration, in the same run:

* centralized: one ``IpAllocator`` call on all 60 agents and all goals;
* teams: the UGV graph (Eq. 9-10: line of sight on the map within ``--sight-m``, other
  pairs at a detour path length, straight line times 1.1-1.6), ``form_teams`` (auto: D
  trigger at 0, split distance 25 m), each goal given to the team of the agent nearest to
  it that can take it, sub-problems built, one ``IpAllocator`` call per team one after the
  other (as one host would run them).

It prints the medians, the ratio teams / centralized (target < 1), the slowest team's IP
(what teams running in parallel would wait for) and the teams' total objective as a share
of the centralized optimum. ``--oracle N`` also measures the partition against brute force
on N tiny graphs (METIS alone and with the local search): the figures in docs/teams.md.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time
from collections.abc import Iterator

import numpy as np
import numpy.typing as npt
import pymetis
from bench_args import at_least, positive_or_inf

from coordinator.allocation_problem import AllocationProblem, Goal
from coordinator.ip import IpAllocator
from coordinator.team_graph import (
    UgvGraph,
    metis_weights,
    pair_distances,
    ugv_visibility,
)
from coordinator.team_partition import MetisPartitioner, cut_weight
from coordinator.teams import TeamAssignment, TeamFormationConfig, form_teams
from coordinator.visibility import visibility_pairs
from protocol.grid import GridGeometry

RESOLUTION_M = 0.25
GEOMETRY = GridGeometry(width=640, height=400, resolution_m=RESOLUTION_M)
N_UGV, N_MAV, N_CLUSTERS = 40, 20, 6
CONFIG = TeamFormationConfig(mode="auto", split_distance_m=25.0)

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def _grid(rng: np.random.Generator) -> BoolArray:
    h, w = GEOMETRY.height, GEOMETRY.width
    blocked = np.zeros((h, w), dtype=bool)
    blocked[[0, -1], :] = True
    blocked[:, [0, -1]] = True
    for _ in range(16):  # wall segments of 20-30 m with a 2.5 m door
        length = int(rng.integers(80, 120))
        if rng.random() < 0.5:
            iy, x0 = int(rng.integers(10, h - 10)), int(rng.integers(0, w - length))
            blocked[iy, x0 : x0 + length] = True
            gap = x0 + int(rng.integers(10, length - 20))
            blocked[iy, gap : gap + 10] = False
        else:
            ix, y0 = int(rng.integers(10, w - 10)), int(rng.integers(0, h - length))
            blocked[y0 : y0 + length, ix] = True
            gap = y0 + int(rng.integers(10, length - 20))
            blocked[gap : gap + 10, ix] = False
    return blocked


def _near(
    rng: np.random.Generator, blocked: BoolArray, centre: FloatArray, sigma_m: float
) -> tuple[int, int]:
    """A free cell drawn around ``centre`` (metres)."""
    while True:
        x, y = rng.normal(centre, sigma_m)
        ix, iy = GEOMETRY.world_to_cell(float(x), float(y))
        if GEOMETRY.contains(ix, iy) and not blocked[iy, ix]:
            return ix, iy


def _xy(cells: list[tuple[int, int]]) -> FloatArray:
    return np.array([GEOMETRY.cell_to_world(ix, iy) for ix, iy in cells], dtype=np.float64)


class Iteration:
    """One iteration's fleet, map and centralized problem."""

    def __init__(self, rng: np.random.Generator, goals_per_agent: int, sight_m: float) -> None:
        self.sight_m = sight_m
        self.blocked = _grid(rng)
        centres = rng.uniform([15.0, 15.0], [145.0, 85.0], size=(N_CLUSTERS, 2))
        sizes = rng.multinomial(N_UGV - 3 * N_CLUSTERS, np.ones(N_CLUSTERS) / N_CLUSTERS) + 3
        cluster_of = np.repeat(np.arange(N_CLUSTERS), sizes)
        ugv_cells = [_near(rng, self.blocked, centres[c], 3.0) for c in cluster_of]
        leaders = rng.choice(N_UGV, size=N_MAV, replace=False)
        mav_cells = [_near(rng, self.blocked, _xy([ugv_cells[u]])[0], 1.0) for u in leaders]
        self.ugv_ids = tuple(f"u{i}" for i in range(N_UGV))
        self.mav_leaders = {f"m{i}": self.ugv_ids[int(u)] for i, u in enumerate(leaders)}
        agent_cells = ugv_cells + mav_cells
        self.ugv_xy = _xy(ugv_cells)
        n_agents = N_UGV + N_MAV
        goal_cells: list[tuple[int, int]] = []
        kinds_g: list[str] = []
        for a, cell in enumerate(agent_cells):
            for g in range(goals_per_agent):
                goal_cells.append(_near(rng, self.blocked, _xy([cell])[0], 6.0))
                kinds_g.append("ugv" if a < N_UGV else ("mav_passive", "mav_active")[g % 2])
        goals = tuple(
            Goal(frontier_id=j, cell=c, xy_m=GEOMETRY.cell_to_world(*c), kind=kinds_g[j])
            for j, c in enumerate(goal_cells)
        )
        axy, gxy = _xy(agent_cells), _xy(goal_cells)
        straight = np.linalg.norm(axy[:, None] - gxy[None], axis=2)
        costs = straight * rng.uniform(1.0, 1.8, straight.shape)
        costs[rng.random(costs.shape) < 0.05] = np.inf
        kinds = ("ugv",) * N_UGV + ("mav",) * N_MAV
        ff, cf = visibility_pairs(
            self.blocked,
            resolution_m=RESOLUTION_M,
            range_m=5.0,
            goals=goals,
            kinds=kinds,
            robot_cells=agent_cells,
        )
        ids = self.ugv_ids + tuple(self.mav_leaders)
        self.problem = AllocationProblem(
            robot_ids=ids,
            kinds=kinds,
            goals=goals,
            costs_m=costs,
            utility=rng.integers(10, 300, len(goals)).astype(np.float64),
            mav_states=(None,) * N_UGV
            + tuple("active" if i % 2 else "passive" for i in range(N_MAV)),
            follows=(None,) * N_UGV + tuple(self.mav_leaders.values()),
            ff_visible=ff,
            cf_visible=cf,
            min_separation_m=1.5,
            rendezvous_m=np.linalg.norm(axy[:, None] - axy[None], axis=2),
        )
        self.detour = rng.uniform(1.1, 1.6, (n_agents, n_agents))

    def graph(self) -> UgvGraph:
        """Eq. 9-10 on this map: straight if in sight, else the detour path length."""
        seen = ugv_visibility(self.blocked, GEOMETRY, self.ugv_xy, range_m=self.sight_m)
        straight = pair_distances(self.ugv_xy)
        paths = straight * self.detour[:N_UGV, :N_UGV]
        return UgvGraph(
            ugv_ids=self.ugv_ids,
            distances_m=pair_distances(self.ugv_xy, visible=seen, path_lengths_m=paths),
        )


def team_problems(problem: AllocationProblem, teams: TeamAssignment) -> list[AllocationProblem]:
    """One problem per team: its agents, and the goals whose nearest able agent is in it."""
    index = {r: i for i, r in enumerate(problem.robot_ids)}
    is_mav_agent = np.array([k == "mav" for k in problem.kinds])
    for_mav = np.array([g.for_mav for g in problem.goals])
    able = np.where(is_mav_agent[:, None] == for_mav[None, :], problem.costs_m, np.inf)
    nearest = np.argmin(able, axis=0)
    goal_team = np.array([teams.team_of[problem.robot_ids[int(a)]] for a in nearest])
    goal_team[~np.isfinite(able.min(axis=0))] = -1  # nobody can reach it
    out = []
    for team in teams.team_ids:
        agents = np.array([index[a] for a in teams.members[team]])
        goals = np.flatnonzero(goal_team == team)
        if not len(goals):
            continue
        assert problem.utility is not None and problem.ff_visible is not None
        assert problem.cf_visible is not None and problem.rendezvous_m is not None
        out.append(
            AllocationProblem(
                robot_ids=tuple(problem.robot_ids[i] for i in agents),
                kinds=tuple(problem.kinds[i] for i in agents),
                goals=tuple(problem.goals[j] for j in goals),
                costs_m=problem.costs_m[np.ix_(agents, goals)],
                utility=problem.utility[goals],
                mav_states=tuple(problem.mav_states[i] for i in agents),
                follows=tuple(problem.follows[i] for i in agents),
                ff_visible=problem.ff_visible[np.ix_(goals, goals)],
                cf_visible=problem.cf_visible[np.ix_(agents, goals)],
                min_separation_m=problem.min_separation_m,
                rendezvous_m=problem.rendezvous_m[np.ix_(agents, agents)],
            )
        )
    return out


def bench(iterations: int, seed: int, goals_per_agent: int, sight_m: float) -> None:
    """Time both modes on the same iterations and print medians and ratios."""
    rng = np.random.default_rng(seed)
    ip = IpAllocator()
    central_t, team_t, partition_t, slowest_t, share, ks = [], [], [], [], [], []
    warm = Iteration(rng, goals_per_agent, sight_m)
    ip.allocate(warm.problem)  # imports, first HiGHS
    for _ in range(iterations):
        it = Iteration(rng, goals_per_agent, sight_m)
        t0 = time.perf_counter()
        central = ip.allocate(it.problem)
        central_t.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        teams = form_teams(it.graph(), it.mav_leaders, CONFIG)
        t1 = time.perf_counter()
        per_team, objective = [], 0.0
        for sub in team_problems(it.problem, teams):
            s0 = time.perf_counter()
            objective += ip.allocate(sub).objective
            per_team.append(time.perf_counter() - s0)
        team_t.append(time.perf_counter() - t0)
        partition_t.append(t1 - t0)
        slowest_t.append(max(per_team, default=0.0))
        share.append(objective / central.objective)
        ks.append(teams.k)
    mc, mt = statistics.median(central_t) * 1e3, statistics.median(team_t) * 1e3
    print(
        f"{N_UGV} UGVs + {N_MAV} MAVs, {len(warm.problem.goals)} goals, {iterations} iterations; "
        f"sight range {sight_m:g} m; teams per iteration: {sorted(ks)}"
    )
    print(f"  centralized IP               median {mc:8.1f} ms")
    print(f"  teams: graph + partition     median {statistics.median(partition_t) * 1e3:8.1f} ms")
    print(f"  teams: total (partition + every team's IP in turn) median {mt:8.1f} ms")
    print(
        f"  ratio teams / centralized = {mt / mc:.3f} "
        f"(target < 1: {'met' if mt < mc else 'NOT met'})"
    )
    print(
        f"  slowest team's IP median {statistics.median(slowest_t) * 1e3:8.1f} ms "
        f"(parallel teams / centralized = "
        f"{(statistics.median(slowest_t) + statistics.median(partition_t)) * 1e3 / mc:.3f})"
    )
    print(
        f"  teams' objective / centralized optimum: median {statistics.median(share):.3f}, "
        f"min {min(share):.3f}"
    )


def _partitions(n: int, k: int) -> Iterator[tuple[int, ...]]:
    for labels in itertools.product(range(k), repeat=n):
        if len(set(labels)) == k and labels[0] == 0:
            yield labels


def oracle(instances: int, seed: int) -> None:
    """Cut / minimum cut on tiny graphs: METIS alone (recursive, seed 0) and the library."""
    rng = np.random.default_rng(seed)
    raw, ours = [], []
    for _ in range(instances):
        n = int(rng.integers(2, 8))
        k = int(rng.integers(2, n + 1))
        groups = rng.integers(0, 3, n)
        xy = rng.normal(0.0, 1.5, (n, 2)) + groups[:, None] * float(rng.choice([1, 3, 10, 30]))
        w = metis_weights(pair_distances(xy))
        best = min(cut_weight(w, p) for p in _partitions(n, k))
        rows, cols = np.nonzero(w)
        adjacency = pymetis.CSRAdjacency(
            adj_starts=np.searchsorted(rows, np.arange(n + 1)).tolist(), adjacent=cols.tolist()
        )
        plain = pymetis.part_graph(
            k,
            adjacency,
            eweights=w[rows, cols].tolist(),
            options=pymetis.Options(seed=0),
            recursive=True,
        )
        raw.append(cut_weight(w, plain.vertex_part) / best if best else 1.0)
        ours.append(cut_weight(w, MetisPartitioner().partition(w, k)) / best if best else 1.0)
    for label, ratios in (("METIS alone", raw), ("MetisPartitioner", ours)):
        r = np.array(ratios)
        print(
            f"  {label:17s} cut / minimum on {instances} graphs (n <= 7): worst {r.max():.3g}, "
            f"optimal on {np.mean(r <= 1 + 1e-12) * 100:.1f}%"
        )


def main(argv: list[str] | None = None) -> int:
    """Parse, generate, time, print."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    parser.add_argument(
        "--iterations", type=at_least(1), default=15, help="seeded iterations timed"
    )
    parser.add_argument(
        "--oracle", type=at_least(0), default=0, help="tiny graphs brute-forced (0: off)"
    )
    parser.add_argument("--seed", type=at_least(0), default=0, help="generator seed")
    parser.add_argument(
        "--goals-per-agent", type=at_least(1), default=3, help="goals near each agent"
    )
    parser.add_argument(
        "--sight-m",
        type=positive_or_inf,
        default=30.0,
        help="range of vib_ij (Eq. 10); inf: unlimited",
    )
    args = parser.parse_args(argv)
    bench(args.iterations, args.seed, args.goals_per_agent, args.sight_m)
    if args.oracle:
        oracle(args.oracle, args.seed + 1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
