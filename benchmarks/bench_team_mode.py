"""Team mode's planners vs the centralized planner, and team mode's distance overhead (issue 11).

Run: python benchmarks/bench_team_mode.py [--iterations N] [--overhead-only | --time-only].

(a) **Partition + per-team IPs for 40 UGVs + 20 MAVs vs one centralized IP.** A seeded office
floor of 160 m x 100 m (0.2 m cells; 8 x 5 rooms of 20 m with 2 m doors, desks in the rooms),
40 UGVs in 6 groups around random places and 20 passive MAVs, MAV i with UGV i. Each agent's
own map is what an 8 m laser (1 degree rays, stopped by walls and desks) saw from where it
is and from two earlier places up to 4 m away; desks it saw are DETECTED on its elevated
layer. The fused map is the join of all agents' maps. Per instance, in the same run:

* centralized: ``TeamPlanner.plan`` (the ``--teams off`` planner) on the fused map with the
  ``ip`` allocator: one IP over all 60 agents;
* team mode: ``TeamModePlanner.plan`` (``--teams auto``, split distance 20 m: the default
  without a comm range; Eq. 10's lengths exact, on the floor planner's own blocks) on the
  same robots, each team on the join of its members' maps; and the same with the lengths on
  1 m blocks (``path_cell_m = 1``, an option), to compare teams and times.

The issue's ratio counts the optimisers on both sides: for team mode the partition (Eq. 11's
trigger, the guess of k, METIS, team ids) plus the slowest team's IP (the leaders solve at
once; all teams one after another is printed too), against the IP's build and solve for the
centralized planner. Neither side counts the map analysis that feeds its optimiser: the
centralized IP's time leaves out its costing (a distance field from every robot), and the
partition's leaves out Eq. 9-10's graph (sight of every pair, path lengths of the occluded
ones). The graph is printed apart, with the ratio it gives when added, and so is the whole
planning step of each mode (costing and graph included). Also printed: whether the 1 m option
formed the exact teams (where not: the cut of each under the exact graph's Eq. 9 weights),
the range of ``d`` ratios between them, and the graph's inputs timed apart (Eq. 10 lengths
by piece must equal, bit for bit, one whole-graph distance-field call).

(b) **Distance overhead of team mode with comm loss vs centralized (Dewan et al. 2013
Fig. 5(a)) on three maps.** Whole explorations (:func:`experiments.teams.run_experiment`) of
``--overhead-ugvs`` UGVs per map and seed, in the three modes of ``tandem-sim experiment
teams``; prints each mode's total distance and the per-map ratios to centralized.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from bench_args import at_least
from team_mode_instances import GEOMETRY, HEIGHT_M, N_MAV, N_UGV, WIDTH_M, Grid, Maps, instance

from coordinator.allocation import Allocation, AllocationProblem, Allocator, make_allocator
from coordinator.exploration import ExplorationConfig
from coordinator.iteration_plan import RobotState
from coordinator.team_config import TeamConfig
from coordinator.team_graph import planner_path_lengths, ugv_visibility
from coordinator.team_mode import TeamModePlanner
from coordinator.team_partition import cut_weight
from coordinator.team_planning import TeamPlanner
from coordinator.team_problem import MavStatus
from coordinator.teams import TeamFormationConfig
from protocol.grid import OCCUPIED

#: Block side (m) of the cheaper Eq. 10 option timed beside the exact default.
COARSE_PATH_CELL_M = 1.0


class _Recording:
    """An allocator that keeps the IP time (build + solve) of every call: one per team."""

    def __init__(self, inner: Allocator) -> None:
        self.inner = inner
        self.uses_utility = getattr(inner, "uses_utility", True)
        self.name = getattr(inner, "name", "recording")
        self.times_s: list[float] = []

    def allocate(self, problem: AllocationProblem) -> Allocation:
        out = self.inner.allocate(problem)
        self.times_s.append(out.build_time_s + out.solve_time_s)
        return out


def _median_ms(values: Sequence[float]) -> float:
    return 1000.0 * statistics.median(values)


@dataclass(frozen=True, slots=True)
class _Timed:
    """One planner's plan of one instance: IP time, team formation time, whole step."""

    ip_s: float
    teams_s: float
    plan_s: float
    slowest_ip_s: float
    k: int
    goals: int
    # Team mode only: Eq. 9-10's graph (part of teams_s), the path planner's map update, and
    # the graph's inputs timed apart.
    graph_s: float = 0.0
    paths_map_s: float = 0.0
    sight_s: float = 0.0
    pieces_s: float = 0.0
    whole_s: float = 0.0

    @property
    def partition_s(self) -> float:
        """Eq. 11's trigger, the guess of k, METIS and the team ids: formation less the graph."""
        return self.teams_s - self.graph_s


def _time_central(
    central: TeamPlanner, robots: list[RobotState], mavs: dict[str, MavStatus], maps: Maps
) -> _Timed:
    floor, elevated = maps.joined(sorted(maps.own))
    allocator = make_allocator("ip")
    t0 = time.perf_counter()
    plan = central.plan(floor, elevated, robots, allocator=allocator, mavs=mavs)
    wall = time.perf_counter() - t0
    ip = plan.allocation.build_time_s + plan.allocation.solve_time_s
    return _Timed(ip, 0.0, wall, ip, 1, len(plan.problem.goals))


def _time_graph_inputs(
    teamed: TeamModePlanner, floor: Grid, robots: list[RobotState]
) -> tuple[float, float, float]:
    """Eq. 10's inputs as the graph computes them (sight of every pair, path lengths of the
    occluded ones by piece) and the path lengths the way it did before: one distance-field
    call on the whole block graph (what the centralized costing runs), which must agree."""
    xy = np.array([(r.x_m, r.y_m) for r in robots if r.kind != "mav"], dtype=np.float64)
    paths = teamed.prepare_paths(floor)
    t0 = time.perf_counter()
    seen = ugv_visibility(floor == OCCUPIED, GEOMETRY, xy)
    t1 = time.perf_counter()
    occluded = ~seen
    pieces = planner_path_lengths(paths, xy, needed=occluded)
    t2 = time.perf_counter()
    starts = [paths.start_cell(float(x), float(y)) for x, y in xy]
    cells = [c for c in starts if c is not None]
    whole = paths.distances(cells).costs(cells)
    t3 = time.perf_counter()
    if len(cells) != len(starts) or not np.array_equal(pieces[occluded], whole[occluded]):
        raise SystemExit("path lengths by piece differ from the whole-graph distance fields")
    return t1 - t0, t2 - t1, t3 - t2


def _time_teams(
    teamed: TeamModePlanner, robots: list[RobotState], mavs: dict[str, MavStatus], maps: Maps
) -> _Timed:
    floor, elevated = maps.joined(sorted(maps.own))
    recording = _Recording(make_allocator("ip"))
    # The fused floor's path planner follows the map: a run updates it with the cells mapped
    # since the last iteration; here every instance is a new building, so it is brought up
    # to the map first and timed on its own (the graph then finds it current).
    t0 = time.perf_counter()
    teamed.prepare_paths(floor)
    paths_map = time.perf_counter() - t0
    t0 = time.perf_counter()
    plan = teamed.plan(floor, elevated, robots, allocator=recording, mavs=mavs)
    wall = time.perf_counter() - t0
    k = teamed.assignment.k if teamed.assignment is not None else 1
    sight, pieces, whole = _time_graph_inputs(teamed, floor, robots)
    ip = plan.allocation.build_time_s + plan.allocation.solve_time_s
    slowest, goals = max(recording.times_s, default=0.0), len(plan.problem.goals)
    teams, graph = plan.timings_s["teams"], plan.timings_s["team_graph"]
    return _Timed(ip, teams, wall, slowest, k, goals, graph, paths_map, sight, pieces, whole)


def _partition(planner: TeamModePlanner) -> frozenset[frozenset[str]]:
    teams = planner.assignment
    return frozenset() if teams is None else frozenset(map(frozenset, teams.members.values()))


def _agreement(
    exact: TeamModePlanner, coarse: TeamModePlanner, floor: Grid, robots: list[RobotState]
) -> tuple[bool, float, float, float]:
    """(same teams, cut of the coarse lengths' teams / cut of the exact ones, both under the
    exact graph's Eq. 9 weights, and the least and greatest ratio coarse / exact of ``d_ij``)."""
    ugvs = [r for r in robots if r.kind != "mav"]
    true, near = exact.graph(floor, ugvs), coarse.graph(floor, ugvs)
    off = ~np.eye(len(ugvs), dtype=bool) & np.isfinite(true.distances_m)
    ratio = near.distances_m[off] / true.distances_m[off]
    team_of = [p.assignment.team_of if p.assignment is not None else {} for p in (coarse, exact)]
    cuts = [cut_weight(true.weights, [m.get(u, 0) for u in true.ugv_ids]) for m in team_of]
    same = _partition(coarse) == _partition(exact)
    cut_ratio = cuts[0] / cuts[1] if cuts[1] > 0 else float(cuts[0] == 0) or math.inf
    return same, cut_ratio, float(ratio.min()), float(ratio.max())


def bench_allocation_time(iterations: int) -> None:
    """(a): the planners on ``iterations`` seeded instances, rotating which goes first."""
    config, team = ExplorationConfig(), TeamConfig()
    central = TeamPlanner(GEOMETRY, config, team)
    formation = TeamFormationConfig(mode="auto")
    # The same team mode with Eq. 10's lengths on 1 m blocks (an option: cheaper, inexact).
    option = TeamFormationConfig(mode="auto", path_cell_m=COARSE_PATH_CELL_M)
    exact = coarse = None
    cs: list[_Timed] = []
    ts: list[_Timed] = []
    opts: list[_Timed] = []
    agree: list[tuple[bool, float, float, float]] = []
    print(
        f"(a) {N_UGV} UGVs + {N_MAV} MAVs on a {WIDTH_M:.0f} m x {HEIGHT_M:.0f} m office "
        f"({GEOMETRY.width} x {GEOMETRY.height} cells), {iterations} instances + 1 warm-up"
    )
    for k in range(iterations + 1):
        robots, mavs, maps = instance(k)
        # One planner of each kind for all instances, as in a run (their grids persist);
        # the team-mode planners' member maps are this instance's.
        if exact is None or coarse is None:
            exact = TeamModePlanner(GEOMETRY, config, team, formation, maps)
            coarse = TeamModePlanner(GEOMETRY, config, team, option, maps)
        exact.maps = coarse.maps = maps
        done: dict[int, _Timed] = {}
        for i in np.roll(np.arange(3), k).tolist():
            done[i] = (
                _time_central(central, robots, mavs, maps)
                if i == 0
                else _time_teams((exact, coarse)[i - 1], robots, mavs, maps)
            )
        c, t, o = done[0], done[1], done[2]
        if k == 0:
            continue  # warm-up: first grids, imports, HiGHS start
        for runs, run in ((cs, c), (ts, t), (opts, o)):
            runs.append(run)
        agree.append(_agreement(exact, coarse, maps.joined(sorted(maps.own))[0], robots))
        print(
            f"  instance {k}: centralized IP {1000 * c.ip_s:6.1f} ms ({c.goals} goals) | "
            f"{t.k} teams: graph {1000 * t.graph_s:5.1f} ms + partition "
            f"{1000 * t.partition_s:4.1f} ms + IPs {1000 * t.ip_s:6.1f} ms ({t.goals} goals) | "
            f"{COARSE_PATH_CELL_M:g} m blocks: graph {1000 * o.graph_s:5.1f} ms, {o.k} teams, "
            f"same: {agree[-1][0]}"
        )
    _report_allocation(cs, ts, opts, agree)


def _report_allocation(
    cs: Sequence[_Timed],
    ts: Sequence[_Timed],
    opts: Sequence[_Timed],
    agree: Sequence[tuple[bool, float, float, float]],
) -> None:
    """(a)'s medians and ratios: centralized ``cs``, team mode ``ts`` (exact Eq. 10), team
    mode on the 1 m blocks option ``opts``, and how the option's teams agree with the exact."""
    central_ms = _median_ms([c.ip_s for c in cs])
    print(
        f"  Eq. 10 on {COARSE_PATH_CELL_M:g} m blocks vs exact: same teams on "
        f"{sum(a[0] for a in agree)} of {len(agree)}; d ratio {min(a[2] for a in agree):.4f}"
        f"..{max(a[3] for a in agree):.4f}; where teams differ, cut (exact weights) ratio "
        f"{[round(a[1], 3) for a in agree if not a[0]]}"
    )
    lines = (
        ("centralized IP (build + solve)", central_ms),
        ("team mode: partition (Eq. 11, k, METIS, ids)", _median_ms([t.partition_s for t in ts])),
        ("team mode: per-team IPs, one after another", _median_ms([t.ip_s for t in ts])),
        ("team mode: slowest team's IP (in parallel)", _median_ms([t.slowest_ip_s for t in ts])),
        ("team mode: Eq. 9-10 graph (sight + lengths)", _median_ms([t.graph_s for t in ts])),
        ("graph inputs apart: line of sight, every pair", _median_ms([t.sight_s for t in ts])),
        ("graph inputs apart: Eq. 10 lengths by piece", _median_ms([t.pieces_s for t in ts])),
        ("the same from whole-graph fields (identical)", _median_ms([t.whole_s for t in ts])),
        (f"the graph on {COARSE_PATH_CELL_M:g} m blocks", _median_ms([o.graph_s for o in opts])),
        ("team mode: fused-map path grids (new map)", _median_ms([t.paths_map_s for t in ts])),
    )
    for what, ms in lines:
        print(f"  median {what:46s} {ms:9.1f} ms")
    # The ratio: partition + per-team IPs over one centralized IP. Both sides are the
    # optimisers alone: the centralized IP's time leaves out the costing that feeds it (the
    # distance fields from every robot), and the partition's leaves out Eq. 9-10's graph that
    # feeds it (sight lines and path lengths: the same kind of map analysis), which is
    # printed apart and in the lines after. The teams' IPs are independent (§IV: each team
    # plans on its own), so with one leader per team they run at once and an iteration waits
    # for the slowest; on one host they run one after another.
    ratios = (
        ("partition + slowest team's IP", [t.partition_s + t.slowest_ip_s for t in ts]),
        ("partition + per-team IPs (one host)", [t.partition_s + t.ip_s for t in ts]),
        ("graph + partition + slowest team's IP", [t.teams_s + t.slowest_ip_s for t in ts]),
        (
            f"the same, graph on {COARSE_PATH_CELL_M:g} m blocks",
            [o.teams_s + o.slowest_ip_s for o in opts],
        ),
    )
    for what, values in ratios:
        print(f"  ratio {what:41s} / centralized IP = {_median_ms(values) / central_ms:7.3f}")
    print(
        "  target < 1 on the first line (the teams' leaders solve their IPs in parallel); "
        "the third line adds the graph's map analysis"
    )
    c_plan, t_plan = _median_ms([c.plan_s for c in cs]), _median_ms([t.plan_s for t in ts])
    print(
        f"  whole planning step (costing and graph included): centralized {c_plan:.0f} ms, "
        f"team mode {t_plan:.0f} ms, ratio {t_plan / c_plan:.3f}"
    )  # fmt: skip


def bench_overhead(
    worlds: Sequence[str], ugvs: int, seeds: int, lossy_comm: str, jobs: int
) -> None:
    """(b): whole explorations in the three modes, per map; ratios to centralized."""
    from experiments.teams import run_experiment
    from experiments.teams_config import TeamsConfig
    from experiments.teams_summary import compare

    cfg = TeamsConfig(
        worlds=tuple(worlds), ugvs=(ugvs,), runs=seeds, lossy_comm=lossy_comm, jobs=jobs
    )
    print(
        f"(b) distance overhead vs centralized, {ugvs} UGVs, ip, seeds 0..{seeds - 1}, "
        f"teams-loss comm {lossy_comm}, {jobs} worker process(es)"
    )
    rows = [o.row for o in run_experiment(cfg)]
    for row in rows:
        state = "completed" if row.completed else row.stopped
        print(
            f"  {row.world:20s} seed {row.seed} {row.mode:12s} {row.total_distance_m:8.1f} m "
            f"{row.iterations:4d} it, teams max {row.team_count_max}, dropped "
            f"{row.messages_dropped}, {state} ({row.wall_time_s:.0f} s)"
        )
    for t in compare(rows):
        print(
            f"  {t['world']:20s} centralized {t['centralized_m']:7.1f} m | teams "
            f"{t['teams_m']:7.1f} m, ratio {t['teams_distance_ratio']:.3f} | teams-loss "
            f"{t['teams-loss_m']:7.1f} m, RATIO {t['teams-loss_distance_ratio']:.3f}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0] if __doc__ else None,
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--iterations", type=at_least(1), default=15, help="(a): instances timed")
    parser.add_argument(
        "--worlds",
        default="corridor,loop_with_corridor,room_with_corner",
        help="(b): the three maps",
    )
    parser.add_argument("--overhead-ugvs", type=at_least(1), default=4, help="(b): UGVs per run")
    parser.add_argument("--seeds", type=at_least(1), default=1, help="(b): seeded starts per map")
    parser.add_argument("--lossy-comm", default="range:10,loss:0.1", help="(b): teams-loss comm")
    parser.add_argument("--jobs", type=at_least(1), default=2, help="(b): worker processes")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--time-only", action="store_true", help="only (a)")
    which.add_argument("--overhead-only", action="store_true", help="only (b)")
    args = parser.parse_args()
    if not args.overhead_only:
        bench_allocation_time(args.iterations)
    if not args.time_only:
        bench_overhead(
            args.worlds.split(","), args.overhead_ugvs, args.seeds, args.lossy_comm, args.jobs
        )


if __name__ == "__main__":
    main()
