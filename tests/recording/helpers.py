"""Messages and files the recording tests share."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from protocol import codec
from protocol.grid import GridGeometry
from protocol.messages import Assignment, CoordStatus, MapDelta, Pose, Report
from recording import Recorder

GEOMETRY = GridGeometry(width=12, height=8, resolution_m=0.25, origin_x_m=-1.0)


def delta(agent: str, seq: int, cells: dict[int, int], *, snapshot: bool = False) -> MapDelta:
    """A floor delta of ``agent`` on GEOMETRY setting ``cells`` (flat index -> value)."""
    idx = np.array(sorted(cells), dtype=np.uint32)
    return MapDelta(
        agent_id=agent,
        epoch=1,
        seq=seq,
        layer="floor",
        geometry=GEOMETRY,
        indices=idx,
        values=np.array([cells[int(i)] for i in idx], dtype=np.int8),
        snapshot=snapshot,
    )


def short_run(fleet: str = "f") -> list[tuple[str, bytes]]:
    """A two-agent iteration's worth of distinct (key, payload) bus messages."""
    out: list[tuple[str, bytes]] = []
    for n, agent in enumerate(("ugv1", "ugv2")):
        base = f"tandem/{fleet}/agent/{agent}"
        out.append((f"{base}/map", codec.encode(delta(agent, 0, {n: 0, 20 + n: 100}))))
        for step in range(3):
            pose = Pose(agent_id=agent, stamp_s=float(step), x_m=0.1 * step, y_m=float(n))
            out.append((f"{base}/pose", codec.encode(pose)))
        goal = Assignment(
            iteration=0,
            agent_id=agent,
            has_goal=True,
            issuer="coord",
            epoch=0,
            goal_x_m=1.0,
            goal_y_m=0.5,
        )
        out.append((f"{base}/assign", codec.encode(goal)))
        report = Report(
            iteration=0,
            agent_id=agent,
            epoch=1,
            outcome="reached",
            distance_m=1.0,
            total_distance_m=1.0 + n,
            last_map_seq=1,
            x_m=1.0,
            y_m=0.5,
            path_xy=np.array([[0.0, float(n)], [1.0, 0.5]], dtype=np.float32),
        )
        out.append((f"{base}/report", codec.encode(report)))
        out.append((f"{base}/map", codec.encode(delta(agent, 1, {40 + n: 0}))))
    out.append(
        (f"tandem/{fleet}/coord/status", codec.encode(CoordStatus(iteration=0, state="done")))
    )
    return out


def record(path: Path, messages: list[tuple[str, bytes]]) -> None:
    """Record ``messages`` with receive times 1 ms apart."""
    with Recorder(path) as recorder:
        for i, (key, payload) in enumerate(messages):
            recorder.take(key, payload, 1_000_000_000 + i * 1_000_000)


class FakePublisher:
    """A publisher of a fake bus: what it puts goes to ``sent`` as (key, payload)."""

    def __init__(self, key: str, sent: list[tuple[str, bytes]]) -> None:
        self.key = key
        self.sent = sent

    def put(self, payload: bytes) -> None:
        self.sent.append((self.key, payload))

    def matched(self) -> bool:
        return True
