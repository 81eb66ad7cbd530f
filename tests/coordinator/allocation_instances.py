"""Random heterogeneous allocation problems for the allocation tests (seeded, tiny)."""

from __future__ import annotations

import numpy as np

from coordinator.allocation_problem import AllocationProblem, Goal


def random_problem(
    rng: np.random.Generator,
    *,
    n_ugv: int = 2,
    n_mav: int = 2,
    n_ugv_goals: int = 3,
    n_mav_goals: int = 3,
    p_unreachable: float = 0.15,
    p_visible: float = 0.35,
    size_m: float = 6.0,
    separation: bool = True,
) -> AllocationProblem:
    """UGVs, MAVs (random states, each following a random UGV), goals of every kind, random
    V, D (straight line times a detour factor, some unreachable), FF/CF pairs and C."""
    ids = tuple(f"u{i}" for i in range(n_ugv)) + tuple(f"m{i}" for i in range(n_mav))
    kinds = ("ugv",) * n_ugv + ("mav",) * n_mav
    n_robots = n_ugv + n_mav
    goal_kinds = ["ugv"] * n_ugv_goals + [
        str(k) for k in rng.choice(["mav_active", "mav_passive"], size=n_mav_goals)
    ]
    goal_xy = rng.uniform(0.0, size_m, size=(len(goal_kinds), 2))
    goals = tuple(
        Goal(frontier_id=j, cell=(j, 0), xy_m=(float(x), float(y)), kind=kind)
        for j, ((x, y), kind) in enumerate(zip(goal_xy, goal_kinds, strict=True))
    )
    robot_xy = rng.uniform(0.0, size_m, size=(n_robots, 2))
    detour = rng.uniform(1.0, 1.6, size=(n_robots, len(goals)))
    costs = np.linalg.norm(robot_xy[:, None] - goal_xy[None], axis=2) * detour
    costs[rng.random(costs.shape) < p_unreachable] = np.inf
    is_mav_goal = np.array([k != "ugv" for k in goal_kinds], dtype=bool)
    ff = (rng.random((len(goals), len(goals))) < p_visible) & ~is_mav_goal[:, None]
    ff &= is_mav_goal[None, :]
    cf = rng.random((n_robots, len(goals))) < p_visible
    cf[n_ugv:] = False
    cf[:, ~is_mav_goal] = False
    states = (None,) * n_ugv + tuple(str(s) for s in rng.choice(["passive", "active"], size=n_mav))
    follows = (None,) * n_ugv + tuple(ids[int(rng.integers(n_ugv))] for _ in range(n_mav))
    rendezvous = np.linalg.norm(robot_xy[:, None] - robot_xy[None], axis=2)
    return AllocationProblem(
        robot_ids=ids,
        kinds=kinds,
        goals=goals,
        costs_m=costs,
        utility=rng.uniform(0.0, 20.0, size=len(goals)).round(1),
        mav_states=states,
        follows=follows,
        ff_visible=ff,
        cf_visible=cf,
        min_separation_m=float(rng.uniform(0.5, 2.5)) if separation else 0.0,
        rendezvous_m=rendezvous,
    )
