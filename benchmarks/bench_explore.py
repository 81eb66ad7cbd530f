"""Wall time of ``tandem-sim explore`` on the default world with 3 UGVs.

Target (issue 2): under 30 s wall on a 2-core machine. Prints the in-process and the
one-process-per-vehicle wall times, their ratio to the 30 s budget, and the share of the
in-process run spent in the coordinator's planning (frontiers, costs, allocation) as the
baseline that the bus and the agents add to.
"""

from __future__ import annotations

import argparse
import time

from sims.fleet import ExploreScenario, run_in_process, run_processes
from sims.worlds import DEFAULT_WORLD

BUDGET_S = 30.0


def main() -> None:
    """Run the scenario both ways and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--world", default=DEFAULT_WORLD)
    parser.add_argument("--ugv", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    scenario = ExploreScenario(world=args.world, ugvs=args.ugv, seed=args.seed)
    start = time.perf_counter()
    one = run_in_process(scenario)
    one_wall = time.perf_counter() - start
    start = time.perf_counter()
    many = run_processes(scenario)
    many_wall = time.perf_counter() - start
    planning = sum(one.allocation_times_s)
    same = one.iterations == many.iterations and all(
        abs(one.agents[a].distance_m - many.agents[a].distance_m) < 1e-9 for a in one.agents
    )
    print(f"world {args.world}, {args.ugv} UGVs, seed {args.seed}: {one.iterations} iterations")
    print(f"in one process   : {one_wall:6.1f} s wall  ratio to budget {one_wall / BUDGET_S:.2f}")
    print(f"one per vehicle  : {many_wall:6.1f} s wall  ratio to budget {many_wall / BUDGET_S:.2f}")
    print(
        f"coordinator planning: {planning:.1f} s ({planning / one_wall:.0%} of the in-process wall)"
    )
    print(f"same iterations and distances in both modes: {same}")


if __name__ == "__main__":
    main()
