"""The UGV agent's owner loop against a fake bus: bad input is counted and changes nothing."""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np
import numpy.typing as npt

from agents.backend import VehiclePose
from agents.ugv import AgentConfig, UgvAgent
from gridmap.planning import GridPathPlanner
from protocol import codec
from protocol.bus import Bus, Envelope
from protocol.errors import BusError
from protocol.grid import FREE, UNKNOWN, GridGeometry
from protocol.messages import Assignment, MapDelta, Report

GEOMETRY = GridGeometry(width=6, height=6, resolution_m=0.5)


class _FakeBus:
    """Records puts; answers queries with ``replies`` or raises ``error``."""

    zid = "z0"

    def __init__(self, replies: list[bytes], error: BusError | None = None) -> None:
        self.replies = replies
        self.error = error
        self.puts: list[tuple[str, bytes]] = []

    def query(
        self, selector: str, *, payload: bytes | None = None, timeout_s: float
    ) -> list[bytes]:
        if self.error is not None:
            raise self.error
        return self.replies

    def put(self, key: str, payload: bytes, qos: str) -> None:
        self.puts.append((key, payload))


class _Still:
    """A vehicle that stays at (0.75, 0.75) unless asked to move; then it jumps to the end."""

    def __init__(self) -> None:
        self.xy = (0.75, 0.75)

    def pose(self) -> VehiclePose:
        return VehiclePose(x_m=self.xy[0], y_m=self.xy[1], yaw_rad=0.0, t_s=0.0)

    def move_along(
        self, path_xy: Sequence[tuple[float, float]], *, max_distance_m: float
    ) -> list[VehiclePose]:
        self.xy = path_xy[-1]
        return [VehiclePose(x_m=self.xy[0], y_m=self.xy[1], yaw_rad=0.0, t_s=1.0)]


class _Blind:
    """A sensor that sees every cell as free."""

    geometry = GEOMETRY

    def observe(
        self, x_m: float, y_m: float, yaw_rad: float
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int8]]:
        idx = np.arange(GEOMETRY.size, dtype=np.int64)
        return idx, np.full(GEOMETRY.size, FREE, dtype=np.int8)


def _agent(bus: _FakeBus) -> UgvAgent:
    return UgvAgent(
        cast(Bus, bus),
        AgentConfig(agent_id="u1", fleet="f", query_timeout_s=0.05),
        vehicle=_Still(),
        sensor=_Blind(),
        planner=GridPathPlanner(0.0),
    )


def _coord_delta(*, snapshot: bool, seq: int = 0) -> MapDelta:
    return MapDelta(
        agent_id="coord",
        epoch=0,
        seq=seq,
        layer="floor",
        geometry=GEOMETRY,
        indices=np.array([1], dtype=np.uint32),
        values=np.array([100], dtype=np.int8),
        snapshot=snapshot,
    )


def test_failed_snapshot_query_is_survived() -> None:
    """A coordinator snapshot query that fails (link outage) leaves the map copy untouched."""
    agent = _agent(_FakeBus([], BusError("session closed")))
    agent._fetch_coord_snapshot()
    assert (agent._coord == UNKNOWN).all() and agent._coord_seq == -1


def test_snapshot_query_answered_with_a_delta_is_rejected() -> None:
    """A delta (not a snapshot) or garbage answering the snapshot query is counted, not joined."""
    agent = _agent(_FakeBus([codec.encode(_coord_delta(snapshot=False)), b"\xc1"]))
    agent._fetch_coord_snapshot()
    assert (agent._coord == UNKNOWN).all() and agent._coord_seq == -1
    assert agent.stats.rejected == {"ProtocolError": 1, "DecodeError": 1}


def test_bad_assignment_is_counted_and_not_taken() -> None:
    """An assignment for another agent, or a wrong type on the assign key, is rejected."""
    agent = _agent(_FakeBus([]))
    other = Assignment(iteration=0, agent_id="u2", has_goal=False)
    for payload in (codec.encode(other), codec.encode(_coord_delta(snapshot=True))):
        agent._handle(Envelope("assign", "sample", "tandem/f/agent/u1/assign", payload))
    assert agent._pending is None and not agent._assigned
    assert agent.stats.rejected == {"ProtocolError": 1, "UnknownMessageError": 1}


def test_far_goal_is_reported_unreachable() -> None:
    """A finite goal far off the grid (valid on the wire) is reported unreachable."""
    bus = _FakeBus([])
    agent = _agent(bus)
    agent._execute(Assignment(iteration=0, agent_id="u1", has_goal=True, goal_x_m=1e308))
    reports = [codec.decode(p, Report) for k, p in bus.puts if k.endswith("/report")]
    assert [r.outcome for r in reports] == ["unreachable"]
    assert reports[0].distance_m == 0.0
