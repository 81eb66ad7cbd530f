"""violations() (the brute-force oracle's judge) catches every kind of broken constraint."""

from __future__ import annotations

import numpy as np
import pytest

from coordinator.allocation import (
    Allocation,
    AllocationError,
    AllocationProblem,
    Goal,
    finish_allocation,
    objective_value,
    violations,
)


def _problem() -> AllocationProblem:
    """UGVs u1, u2; passive m1 (follows u1), passive m2 (follows u1), active m3.

    Goals: 0, 1 UGV goals 0.5 m apart; 2, 3 MAV goals. u1 at goal 0 sees goal 2; u2 where it
    stands sees goal 3.
    """
    xs = [0.0, 0.5, 4.0, 8.0]
    kinds = ["ugv", "ugv", "mav_passive", "mav_active"]
    goals = tuple(
        Goal(frontier_id=j, cell=(j, 0), xy_m=(x, 0.0), kind=k)
        for j, (x, k) in enumerate(zip(xs, kinds, strict=True))
    )
    ff = np.zeros((4, 4), dtype=bool)
    ff[0, 2] = True
    cf = np.zeros((5, 4), dtype=bool)
    cf[1, 3] = True
    return AllocationProblem(
        robot_ids=("u1", "u2", "m1", "m2", "m3"),
        kinds=("ugv", "ugv", "mav", "mav", "mav"),
        goals=goals,
        costs_m=np.full((5, 4), 2.0),
        mav_states=(None, None, "passive", "passive", "active"),
        follows=(None, None, "u1", "u1", None),
        ff_visible=ff,
        cf_visible=cf,
        min_separation_m=1.0,
        rendezvous_m=np.full((5, 5), 3.0),
    )


def _alloc(
    problem: AllocationProblem, recall: dict[str, str] | None = None, **goals: int
) -> Allocation:
    goal_of: dict[str, int | None] = dict.fromkeys(problem.robot_ids)
    goal_of.update(goals)
    return finish_allocation(problem, goal_of, recall)


def test_a_feasible_allotment_has_no_violations() -> None:
    """u1 to 0 watches m1 at 2; u2 stays and watches m3 at 3."""
    p = _problem()
    got = _alloc(p, u1=0, m1=2, m3=3)
    assert violations(p, got) == []
    assert got.watcher_of == {"m1": "u1", "m3": "u2"}
    assert got.objective == pytest.approx(objective_value(p, got.goal_of, got.recall))


@pytest.mark.parametrize(
    ("goals", "recall", "message"),
    [
        ({"u1": 0, "u2": 1}, None, "min distance: goals 0 and 1"),
        ({"u1": 0, "m3": 2, "m1": 2}, None, "Eq. 8: goal 2 allotted to"),
        ({"u1": 2}, None, "u1: goal 2 is of the wrong kind"),
        ({"m3": 2}, None, "Eq. 7: no UGV sees m3 at goal 2"),
        ({"u2": 0, "m3": 3}, None, "Eq. 7: no UGV sees m3 at goal 3"),
        ({"u1": 0, "m1": 2, "m2": 3}, None, "transitions: UGV u1 helps 2 MAVs"),
        ({"u1": 0, "m1": 2}, {"m3": "u1"}, "transitions: UGV u1 helps 2 MAVs"),
        ({}, {"m1": "u1"}, "only an active MAV can rejoin"),
        ({"m3": 3}, {"m3": "u1"}, "a recalled MAV cannot also take goal 3"),
    ],
)
def test_each_broken_constraint_is_reported(
    goals: dict[str, int], recall: dict[str, str] | None, message: str
) -> None:
    """One allotment per constraint, each breaking only that one."""
    p = _problem()
    found = violations(p, _alloc(p, recall, **goals))
    assert any(message in v for v in found), found


def test_unlaunched_passive_mav_is_reported() -> None:
    """hp: a passive MAV with a goal must be launched by the UGV it follows."""
    p = _problem()
    good = _alloc(p, u1=0, m1=2)
    bad = Allocation(goal_of=good.goal_of, launch={}, watcher_of=good.watcher_of)
    assert any("hp: launch must be" in v for v in violations(p, bad))


def test_out_of_range_goal_is_reported() -> None:
    """A goal index outside the problem is reported (and refused by finish_allocation)."""
    p = _problem()
    bad = Allocation(goal_of={**dict.fromkeys(p.robot_ids), "u1": 7})
    assert violations(p, bad) == ["u1: goal 7 out of range"]
    with pytest.raises(AllocationError, match="goal_of\\['u1'\\] = 7 is not an index"):
        finish_allocation(p, bad.goal_of)


def test_missing_robot_is_reported() -> None:
    """goal_of names every robot."""
    p = _problem()
    assert violations(p, Allocation(goal_of={"u1": None}))[0].startswith("goal_of must name")


def test_visibility_can_be_left_out_of_the_check() -> None:
    """Relaxed allotments (nearest, relaxed IP) are checked without Eq. 7."""
    p = _problem()
    assert violations(p, _alloc(p, m3=2), visibility=False) == []
