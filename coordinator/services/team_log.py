"""What a run records of its plans: each iteration's teams (team mode), goals left unallotted."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from coordinator.iteration_plan import IterationPlan, RobotState
from coordinator.team_mode import TeamModePlanner, team_leader
from coordinator.team_planning import TeamPlanner

__all__ = ["TeamLog", "unallottable_goals"]


class TeamLog:
    """Each iteration's teams (``TeamAssignment.to_dict`` plus each team's leader)."""

    def __init__(self) -> None:
        #: One entry per iteration, in order.
        self.history: list[dict[str, object]] = []

    def note(
        self, planner: TeamPlanner | TeamModePlanner, states: Sequence[RobotState], iteration: int
    ) -> None:
        """Record ``iteration``'s teams (the last plan of an iteration planned twice)."""
        if not isinstance(planner, TeamModePlanner) or planner.assignment is None:
            return
        teams = planner.assignment
        kinds = {r.agent_id: r.kind for r in states}
        entry: dict[str, object] = {"iteration": iteration, **teams.to_dict()}
        entry["leaders"] = {str(t): team_leader(teams.members[t], kinds) for t in teams.team_ids}
        if self.history and self.history[-1]["iteration"] == iteration:
            self.history[-1] = entry
        else:
            self.history.append(entry)

    @staticmethod
    def final(planner: TeamPlanner | TeamModePlanner) -> dict[str, int]:
        """Agent id -> team id of the last teams formed (empty outside team mode)."""
        if not isinstance(planner, TeamModePlanner) or planner.assignment is None:
            return {}
        return dict(planner.assignment.team_of)


def unallottable_goals(plan: IterationPlan) -> int:
    """How many reachable goals are left that no allotment can take, 0 if it can take some.

    Goals are reachable but no allotment is feasible when every robot is left without a goal
    or only watches (a MAV goal no UGV can watch, Eq. 7): nothing would ever change, so the
    run is as done as it gets.
    """
    if plan.allocation.recall or not all(
        g is None or g in plan.watch_goals for g in plan.allocation.goal_of.values()
    ):
        return 0
    return int(np.isfinite(plan.problem.costs_m).any(axis=0).sum())
