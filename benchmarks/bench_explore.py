"""Whole explorations through the real fleet (bus, agents, lasers), exact vs coarse planner.

Three modes, each printing ratios against the exact planner (today's default) measured in the
same run:

* default: ``tandem-sim explore`` on the default world with 3 UGVs, in one process and one
  process per vehicle (issue 2's budget: 30 s wall on 2 cores);
* ``--worlds``: every built-in world x seeds, both planners: completion, floor coverage and
  total distance per pair (what making the coarse planner the default changes);
* ``--warehouse CELLS``: a warehouse of about CELLS cells (see ``bench_scale.warehouse``),
  3 (``--ugv``) UGVs in one process: iteration medians and the coordinator's planning part
  for the fleets before this release (exact or coarse coordinator, agents that ignore its
  path and re-plan on the fine grid: capped at ``--exact-iterations``, both take seconds per
  iteration) and today's fleet (coarse coordinator, agents that drive its path), whose whole
  exploration is timed.

Medians are over ``--repeat`` interleaved repeats (exact, coarse, exact, coarse, ...).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from bench_args import at_least

from coordinator.exploration import ExplorationConfig
from gridmap.map_server import save_map
from sims.explore import explore
from sims.fleet import run_in_process, run_processes
from sims.scenario import ExploreScenario
from sims.worlds import DEFAULT_WORLD, world_names

BUDGET_S = 30.0
BASELINE = Path(__file__).resolve().parents[1] / "tests" / "data" / "explore_baseline.json"


@contextmanager
def planner_default(name: str, agents: str = "follow") -> Iterator[None]:
    """Make ``name`` the default ``ExplorationConfig.planner`` (the one-line switch).

    ``agents="follow"`` is today's fleet: agents drive the coordinator's path (and plan with
    ``CoarsePathPlanner`` only when their map blocks it). ``agents="replan"`` is the fleet
    before it (the baseline): agents ignore the coordinator's path, wait for its map and
    re-plan on the fine grid with ``GridPathPlanner``.
    """
    import sims.simulated
    from agents.explorer import ExplorerAgent
    from gridmap.coarse_planner import CoarsePathPlanner
    from gridmap.planning import GridPathPlanner

    defaults = ExplorationConfig.__init__.__kwdefaults__
    if defaults is None:  # pragma: no cover - the dataclass has keyword-only fields
        raise RuntimeError("ExplorationConfig has no keyword defaults")
    old = defaults["planner"]
    defaults["planner"] = name
    # Benchmark-only wiring: the factory looks its planner class up at call time.
    module = vars(sims.simulated)
    planned_path = ExplorerAgent._planned_path
    if agents == "replan":
        module["CoarsePathPlanner"] = GridPathPlanner
        ExplorerAgent._planned_path = lambda self, assignment: None  # type: ignore[method-assign]
    try:
        yield
    finally:
        defaults["planner"] = old
        module["CoarsePathPlanner"] = CoarsePathPlanner
        ExplorerAgent._planned_path = planned_path  # type: ignore[method-assign]


def summarise(scenario: ExploreScenario, planner: str, agents: str = "follow") -> dict[str, Any]:
    """One in-process run's summary with ``planner`` as the default, plus its wall time."""
    with planner_default(planner, agents):
        start = time.perf_counter()
        summary = explore(scenario).summary()
        summary["bench_wall_s"] = time.perf_counter() - start
    return summary


def default_world(args: argparse.Namespace) -> None:
    """Issue 2's figures: the default world in one process and one process per vehicle."""
    scenario = ExploreScenario(world=args.world, ugvs=args.ugv, seed=args.seed)
    for planner in ("exact", "coarse"):
        with planner_default(planner, "replan" if planner == "exact" else "follow"):
            start = time.perf_counter()
            one = run_in_process(scenario)
            one_wall = time.perf_counter() - start
            start = time.perf_counter()
            many = run_processes(scenario) if planner == "exact" else None
            many_wall = time.perf_counter() - start
        planning = sum(one.allocation_times_s)
        print(f"[{planner}] world {args.world}, {args.ugv} UGVs, seed {args.seed}: "
              f"{one.iterations} iterations, in one process {one_wall:.1f} s "
              f"(ratio to budget {one_wall / BUDGET_S:.2f}), coordinator planning "
              f"{planning:.1f} s ({planning / one_wall:.0%})")  # fmt: skip
        if many is not None:
            same = one.iterations == many.iterations and all(
                abs(one.agents[a].distance_m - many.agents[a].distance_m) < 1e-9 for a in one.agents
            )
            print(f"[{planner}] one per vehicle {many_wall:.1f} s; same results: {same}")


def every_world(args: argparse.Namespace) -> None:
    """Both planners on every built-in world and seed; the exact side from the baseline file
    when it holds the pair (it is deterministic), measured otherwise."""
    recorded = {(r["world"], r["seed"]): r for r in json.loads(BASELINE.read_text())["runs"]}
    print(f"{'world':<20} {'seed':>4} {'exact m':>9} {'coarse m':>9} {'ratio':>6} "
          f"{'cov exact':>9} {'cov coarse':>10} {'done':>5} {'wall ex/co s':>13}")  # fmt: skip
    ratios = []
    for seed in range(args.seeds):
        for world in world_names():
            scenario = ExploreScenario(world=world, seed=seed, ugvs=args.ugv)
            base = recorded.get((world, seed)) if args.ugv == 3 else None
            wall_exact = float("nan")
            if base is None or args.measure_exact:
                exact = summarise(scenario, "exact", "replan")
                wall_exact = exact["bench_wall_s"]
                base = {"total_distance_m": exact["total_distance_m"],
                        "floor_coverage": exact["coverage"]["floor"]}  # fmt: skip
            coarse = summarise(scenario, "coarse")
            ratio = coarse["total_distance_m"] / base["total_distance_m"]
            ratios.append(ratio)
            print(f"{world:<20} {seed:>4} {base['total_distance_m']:>9.1f} "
                  f"{coarse['total_distance_m']:>9.1f} {ratio:>6.3f} "
                  f"{base['floor_coverage']:>9.4f} {coarse['coverage']['floor']:>10.4f} "
                  f"{coarse['completed']!s:>5} {wall_exact:>6.1f}/{coarse['bench_wall_s']:<6.1f}",
                  flush=True)  # fmt: skip
    worse = sum(r > 1.03 for r in ratios)
    print(f"distance ratio coarse/exact: median {statistics.median(ratios):.3f}, "
          f"geometric mean {statistics.geometric_mean(ratios):.3f}, "
          f"{worse} of {len(ratios)} pairs more than 3 % longer")  # fmt: skip


def warehouse_runs(args: argparse.Namespace) -> None:
    """The building-scale figures on a tiled warehouse.

    Three fleets: the exact planner with re-planning agents (capped at
    ``--exact-iterations``), the coarse planner with re-planning agents (same cap; the agents
    re-plan on the fine grid), and today's: the coarse planner with agents that drive its
    paths (a whole exploration).
    """
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_scale import warehouse

    truth = warehouse(args.warehouse)
    geo = truth.geometry
    runs: dict[str, list[dict[str, Any]]] = {"exact": [], "coarse": [], "coarse+paths": []}
    with tempfile.TemporaryDirectory(prefix="tandem-bench-") as tmp:
        yaml_path, _ = save_map(truth, Path(tmp) / "warehouse")
        print(f"warehouse {geo.width} x {geo.height} = {geo.size} cells at "
              f"{geo.resolution_m} m, {args.ugv} UGVs")  # fmt: skip
        full = ExploreScenario(world=str(yaml_path), ugvs=args.ugv, seed=args.seed)
        capped = ExploreScenario(world=str(yaml_path), ugvs=args.ugv, seed=args.seed,
                                 max_iterations=args.exact_iterations)  # fmt: skip
        for _ in range(args.repeat):
            runs["exact"].append(summarise(capped, "exact", "replan"))
            runs["coarse"].append(summarise(capped, "coarse", "replan"))
            runs["coarse+paths"].append(summarise(full, "coarse", "follow"))
    med = {name: {
        "iteration": statistics.median(r["iteration_time_s"]["median"] for r in rows),
        "planning": statistics.median(r["planning_time_s"]["median"] for r in rows),
        "wall": statistics.median(r["bench_wall_s"] for r in rows),
    } for name, rows in runs.items()}  # fmt: skip
    print(f"{'fleet':<15} {'iteration ms':>12} {'planning ms':>12} {'x iteration':>11} "
          f"{'x planning':>10}")  # fmt: skip
    base = med["exact"]
    for name, m in med.items():
        print(f"{name:<15} {1e3 * m['iteration']:>12.1f} {1e3 * m['planning']:>12.1f} "
              f"{base['iteration'] / m['iteration']:>11.1f} "
              f"{base['planning'] / m['planning']:>10.1f}")  # fmt: skip
    last = runs["coarse+paths"][-1]
    wall = med["coarse+paths"]["wall"]
    print(f"whole exploration (coarse planner, agents on its paths): "
          f"completed {last['completed']}, "
          f"{last['iterations']} iterations, floor coverage {last['coverage']['floor']:.4f}, "
          f"{last['total_distance_m']:.0f} m, {wall:.1f} s wall (ratio to the 30 s target "
          f"{wall / BUDGET_S:.2f})")  # fmt: skip
    share = med["coarse+paths"]["planning"] / med["coarse+paths"]["iteration"]
    print(
        f"coordinator planning share of that iteration: {share:.0%} (the rest: the map "
        "broadcast and fusion, the agents' path checks, driving and sensing, the bus)"
    )


def main() -> None:
    """Pick the mode and run it."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    parser.add_argument("--world", default=DEFAULT_WORLD, help="world of the default mode")
    parser.add_argument("--ugv", type=at_least(1), default=3, help="UGVs per run")
    parser.add_argument("--seed", type=at_least(0), default=0, help="scenario seed")
    parser.add_argument("--worlds", action="store_true", help="every world x seed, both planners")
    parser.add_argument("--seeds", type=at_least(1), default=5, help="seeds 0..N-1 in --worlds")
    parser.add_argument("--measure-exact", action="store_true",
                        help="in --worlds, run the exact planner too instead of reading the "
                        "recorded baseline")  # fmt: skip
    parser.add_argument("--warehouse", type=at_least(0), default=0, help="cells of a warehouse map")
    parser.add_argument("--exact-iterations", type=at_least(1), default=15,
                        help="iterations of the exact planner on the warehouse")  # fmt: skip
    parser.add_argument("--repeat", type=at_least(1), default=1, help="interleaved repeats")
    args = parser.parse_args()
    if args.worlds:
        every_world(args)
    elif args.warehouse:
        warehouse_runs(args)
    else:
        default_world(args)


if __name__ == "__main__":
    main()
