"""h-hop neighbourhood views for the local algorithm, and their assembly from records.

A robot's *record* is what it knows about itself: its ``Robot`` (id, primitives and the
targets they sense with weights; on the wire, ``records.encode_robot``). A *view* is the
``TrackingProblem`` made of the records of all robots within ``radius`` hops in the
communication graph (robots that share a target are neighbours), with the targets they
sense. ``layered.local_decision`` needs radius ``rounds_needed(h) = 3 h``.

Peer to peer, each synchronous round every robot sends every record it knows to its
neighbours and merges what it receives; after k rounds it holds exactly the records of
robots within k hops, so ``merge_records`` of them equals ``cut_view(problem, i, k)``.
Neighbours are known locally: a robot hears the robots that sense its targets.
"""

from __future__ import annotations

from collections.abc import Iterable

from coordinator.tracking.errors import TrackingError
from coordinator.tracking.model import Robot, TrackingProblem

__all__ = ["cut_view", "hop_distances", "merge_records", "rounds_needed"]


def rounds_needed(h: int) -> int:
    """Synchronous message rounds a robot needs to assemble its view for ``h`` layers."""
    if h < 1:
        raise TrackingError(f"h must be >= 1, got {h}")
    return 3 * h


def hop_distances(problem: TrackingProblem, robot_id: int, radius: int) -> dict[int, int]:
    """Breadth-first hop distance from ``robot_id`` to every robot within ``radius``."""
    graph = problem.communication_graph()
    if robot_id not in graph:
        raise TrackingError(f"no robot with id {robot_id}")
    dist = {robot_id: 0}
    frontier = [robot_id]
    for d in range(1, radius + 1):
        nxt = sorted({n for r in frontier for n in graph[r] if n not in dist})
        for n in nxt:
            dist[n] = d
        frontier = nxt
    return dist


def _view_of(robots: Iterable[Robot]) -> TrackingProblem:
    rs = tuple(sorted(robots, key=lambda r: r.robot_id))
    targets = sorted({t for r in rs for p in r.primitives for t in p.targets})
    return TrackingProblem(robots=rs, targets=tuple(targets))


def cut_view(problem: TrackingProblem, robot_id: int, radius: int) -> TrackingProblem:
    """The view of ``robot_id``: robots within ``radius`` hops and the targets they sense."""
    keep = hop_distances(problem, robot_id, radius)
    return _view_of(r for r in problem.robots if r.robot_id in keep)


def merge_records(records: Iterable[Robot]) -> TrackingProblem:
    """Assemble a view from records; the same robot twice must carry the same data."""
    robots: dict[int, Robot] = {}
    for r in records:
        if r.robot_id in robots and robots[r.robot_id] != r:
            raise TrackingError(f"two different records for robot {r.robot_id}")
        robots[r.robot_id] = r
    if not robots:
        raise TrackingError("cannot build a view from no records")
    return _view_of(robots.values())
