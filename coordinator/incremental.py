"""The ``incremental`` allocator: best agent-goal pair first, then the next, until none is left.

Dewan et al. 2013 §VI compare the IP with incremental allotment (Burgard et al. 2005, [9];
Sawhney et al. 2009, [11]): "first finds the best agent-frontier allotment based on an
objective function", then continues "till all agents have been allotted the frontiers",
with the same objective (Eq. 6) evaluated per pair. Here a pair's worth is its term of Eq. 6
(``V/D`` for a goal, ``1/D`` for an active MAV rejoining a UGV), and each pick must keep the
allotment feasible under the same constraints as the IP:

* one goal per agent and one agent per goal (Eq. 8);
* no two allotted goals of a layer closer than C (this is what Burgard's utility update does
  around a chosen target: neighbouring goals stop counting);
* Eq. 7: a MAV goal is taken only if a UGV already bound for a goal that sees it does, or a
  still free UGV that sees it from where it is can be kept there (it then gets no goal);
* one transition (hp or ha) per UGV per iteration, and a passive MAV is launched only by the
  UGV it follows.
"""

from __future__ import annotations

import time

import numpy as np

from coordinator.allocation_outcome import Allocation, finish_allocation
from coordinator.allocation_problem import AllocationProblem
from coordinator.allocation_terms import ProblemTerms, problem_terms

__all__ = ["IncrementalAllocator"]


class IncrementalAllocator:
    """Greedy sequential allotment by the per-pair value of Eq. 6.

    Args:
        visibility: respect Eq. 7 (False: the relaxed variant).
        separation: respect the minimum distance C.
    """

    name = "incremental"

    def __init__(self, *, visibility: bool = True, separation: bool = True) -> None:
        self.visibility = visibility
        self.separation = separation

    def allocate(self, problem: AllocationProblem) -> Allocation:
        """Pick the best feasible pair, repeatedly; ties go to the lower agent, then goal."""
        t0 = time.perf_counter()
        terms = problem_terms(problem)
        state = _State(problem, terms, visibility=self.visibility, separation=self.separation)
        t1 = time.perf_counter()
        state.run()
        t2 = time.perf_counter()
        return finish_allocation(
            problem,
            state.goal_of,
            state.recall,
            build_time_s=t1 - t0,
            solve_time_s=t2 - t1,
            terms=terms,
        )


class _State:
    """The partial allotment and the candidate pairs still alive."""

    def __init__(
        self,
        problem: AllocationProblem,
        terms: ProblemTerms,
        *,
        visibility: bool,
        separation: bool,
    ) -> None:
        self.problem = problem
        self.t = terms
        self.visibility = visibility
        n_robots, n_goals = terms.allowed.shape
        self.ids = problem.robot_ids
        self.goal_of: dict[str, int | None] = dict.fromkeys(self.ids)
        self.recall: dict[str, str] = {}
        self.busy = np.zeros(n_robots, dtype=bool)  # agent has its goal (or ha) or is kept
        self.kept = np.zeros(n_robots, dtype=bool)  # UGV kept in place as a watcher (Eq. 7)
        self.taken = np.zeros(n_goals, dtype=bool)
        self.blocked = np.zeros(n_goals, dtype=bool)  # closer than C to a taken goal
        self.seen = np.zeros(n_goals, dtype=bool)  # MAV goals seen from a taken UGV goal
        self.transitions = np.zeros(n_robots, dtype=np.int64)
        self.near: list[list[int]] = [[] for _ in range(n_goals)]
        if separation:
            for a, b in terms.close_pairs:
                self.near[int(a)].append(int(b))
                self.near[int(b)].append(int(a))
        # The worth of a UGV's best goal: the cheapest UGV to keep as a watcher loses least.
        self.best_of = terms.value.max(axis=1, initial=0.0)
        go_r, go_g = np.nonzero(terms.allowed)
        ha_k, ha_i = np.nonzero(terms.recall_allowed)
        worth = np.concatenate([terms.value[go_r, go_g], terms.recall_value[ha_k, ha_i]])
        kind = np.concatenate([np.zeros(len(go_r), dtype=int), np.ones(len(ha_k), dtype=int)])
        first = np.concatenate([go_r, ha_i])  # the agent that moves
        second = np.concatenate([go_g, ha_k])  # its goal, or the UGV it rejoins
        order = np.lexsort((second, first, -worth))
        self.pairs = [(int(kind[c]), int(first[c]), int(second[c])) for c in order]

    def run(self) -> None:
        """Take the best pair that keeps the allotment feasible until none is left."""
        while self.pairs:
            alive: list[tuple[int, int, int]] = []
            picked = False
            for pair in self.pairs:
                if picked:
                    alive.append(pair)
                    continue
                status = self._status(*pair)
                if status == "take":
                    self._take(*pair)
                    picked = True
                elif status == "wait":
                    alive.append(pair)
            self.pairs = alive
            if not picked:
                return

    def _status(self, kind: int, agent: int, other: int) -> str:
        """``take`` (feasible now), ``wait`` (may become feasible) or ``dead`` (never)."""
        t = self.t
        if self.busy[agent]:
            return "dead"
        if kind == 1:  # ha: active MAV `agent` rejoins UGV `other`
            return "dead" if self.transitions[other] else "take"
        goal = other
        if self.taken[goal] or self.blocked[goal]:
            return "dead"
        if t.is_passive[agent] and self.transitions[t.leader[agent]]:
            return "dead"
        if t.is_mav[agent] and self.visibility and self._watcher(goal) is None:
            return "wait"
        return "take"

    def _watcher(self, goal: int) -> int | None:
        """-1 if a taken UGV goal sees ``goal``, else the UGV to keep, else None."""
        if self.seen[goal]:
            return -1
        t = self.t
        viewers = np.flatnonzero(t.cf[:, goal])
        kept = viewers[self.kept[viewers]]
        if len(kept):
            return int(kept[0])
        free = viewers[~self.busy[viewers]]
        if not len(free):
            return None
        return int(free[np.argmin(self.best_of[free])])

    def _take(self, kind: int, agent: int, other: int) -> None:
        t = self.t
        self.busy[agent] = True
        if kind == 1:
            self.recall[self.ids[agent]] = self.ids[other]
            self.transitions[other] += 1
            return
        goal = other
        if t.is_mav[agent] and self.visibility:
            watcher = self._watcher(goal)
            if watcher is not None and watcher >= 0:
                self.kept[watcher] = True
                self.busy[watcher] = True
        if t.is_passive[agent]:
            self.transitions[t.leader[agent]] += 1
        self.goal_of[self.ids[agent]] = goal
        self.taken[goal] = True
        self.blocked[self.near[goal]] = True
        if t.is_ugv[agent]:
            self.seen |= t.ff[goal]
