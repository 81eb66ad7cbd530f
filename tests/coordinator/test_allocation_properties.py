"""Hypothesis: ip and incremental allotments satisfy every constraint; ip >= incremental."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from coordinator.allocation import (
    AllocationProblem,
    IncrementalAllocator,
    IpAllocator,
    NearestAllocator,
    violations,
)
from tests.coordinator.allocation_instances import random_problem


@st.composite
def problems(draw: st.DrawFn) -> AllocationProblem:
    """Random heterogeneous problems of up to 4 UGVs, 3 MAVs, 10 + 8 goals."""
    seed = draw(st.integers(0, 2**32 - 1))
    n_ugv = draw(st.integers(1, 4))
    return random_problem(
        np.random.default_rng(seed),
        n_ugv=n_ugv,
        n_mav=draw(st.integers(0, 3)),
        n_ugv_goals=draw(st.integers(0, 10)),
        n_mav_goals=draw(st.integers(0, 8)),
        p_unreachable=draw(st.sampled_from([0.0, 0.2, 0.6])),
        p_visible=draw(st.sampled_from([0.0, 0.2, 0.6, 1.0])),
        separation=draw(st.booleans()),
    )


@settings(max_examples=60, deadline=None)
@given(problems())
def test_every_allotment_satisfies_every_constraint(problem: AllocationProblem) -> None:
    """ip and incremental never break Eq. 7, Eq. 8, C or the transition rules; ip >= greedy."""
    ip = IpAllocator().allocate(problem)
    greedy = IncrementalAllocator().allocate(problem)
    assert violations(problem, ip) == []
    assert violations(problem, greedy) == []
    assert ip.objective >= greedy.objective - 1e-9


@settings(max_examples=30, deadline=None)
@given(problems())
def test_relaxed_allotments_satisfy_the_remaining_constraints(problem: AllocationProblem) -> None:
    """Without Eq. 7 the allotments still obey Eq. 8, C and the transitions."""
    for allocator in (IpAllocator(visibility=False), IncrementalAllocator(visibility=False)):
        assert violations(problem, allocator.allocate(problem), visibility=False) == []


@settings(max_examples=30, deadline=None)
@given(problems())
def test_nearest_gives_every_robot_a_goal_of_its_kind(problem: AllocationProblem) -> None:
    """nearest: a UGV gets a UGV goal, a MAV a MAV goal, the closest reachable one."""
    got = NearestAllocator().allocate(problem)
    for i, robot in enumerate(problem.robot_ids):
        is_mav = problem.kinds[i] == "mav"
        same_kind = [j for j, g in enumerate(problem.goals) if g.for_mav == is_mav]
        finite = [j for j in same_kind if np.isfinite(problem.costs_m[i, j])]
        goal = got.goal_of[robot]
        if not finite:
            assert goal is None
        else:
            assert goal in finite
            assert problem.costs_m[i, goal] == min(problem.costs_m[i, j] for j in finite)
