"""The inspection agent against a fake bus port: routes in, inspection reports out."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pytest

from agents.backend import VehiclePose
from agents.base import AgentConfig
from agents.inspector import InspectionAgent
from protocol import codec
from protocol.messages import AgentStatus, CoordStatus, InspectionReport, Report, Route
from tests.protocol.fake_port import FakePort

ROUTE_KEY = "tandem/f/agent/r1/route"


class _Jumper:
    """A vehicle that jumps along each leg, counting the straight-line distance."""

    def __init__(self) -> None:
        self.xy = (0.0, 0.0)

    def pose(self) -> VehiclePose:
        return VehiclePose(x_m=self.xy[0], y_m=self.xy[1], yaw_rad=0.0, t_s=0.0)

    def move_along(
        self, path_xy: Sequence[tuple[float, float]], *, max_distance_m: float
    ) -> list[VehiclePose]:
        poses, travelled = [], 0.0
        for a, b in itertools.pairwise(path_xy):
            travelled += float(np.hypot(b[0] - a[0], b[1] - a[1]))
            poses.append(
                VehiclePose(x_m=b[0], y_m=b[1], yaw_rad=0.0, t_s=1.0, travelled_m=travelled)
            )
        self.xy = path_xy[-1]
        return poses


class _Camera:
    """Sees target 3 from x >= 1 and target 5 from y >= 1."""

    def capture(self, x_m: float, y_m: float, yaw_rad: float) -> npt.NDArray[np.uint32]:
        seen = [t for t, ok in ((3, x_m >= 1), (5, y_m >= 1)) if ok]
        return np.array(seen, dtype=np.uint32)


def _route(agent: str = "r1") -> Route:
    return Route(
        plan_id=2,
        agent_id=agent,
        path_xy=np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]),
        stops=np.array([1, 2], dtype=np.uint32),
        stop_yaw_rad=np.array([0.0, 1.5]),
        stop_ids=np.array([10, 11], dtype=np.uint32),
    )


def _agent(port: FakePort) -> InspectionAgent:
    agent = InspectionAgent(
        port, AgentConfig(agent_id="r1", kind="mav", fleet="f"), vehicle=_Jumper(), camera=_Camera()
    )
    agent._wire()
    return agent


def test_a_route_is_driven_and_reported_on_the_inspection_stream() -> None:
    """The route is driven stop to stop; the report carries the distance, path and seen ids."""
    port = FakePort()
    agent = _agent(port)
    port.deliver(ROUTE_KEY, codec.encode(_route()))
    agent.loop.drain()
    agent._tick()
    (report,) = port.sent("/inspection-report", InspectionReport)
    assert report.plan_id == 2 and report.distance_m == pytest.approx(2.0)
    assert report.seen_ids.tolist() == [3, 5]
    assert report.path_xy.tolist() == [[0, 0], [1, 0], [1, 1]]
    assert agent.engaged and agent.stats.distance_m == pytest.approx(2.0)


def test_a_route_for_another_robot_or_of_another_type_is_rejected() -> None:
    """Another robot's route, or an exploration message on the route key, is not driven."""
    port = FakePort()
    agent = _agent(port)
    port.deliver(ROUTE_KEY, codec.encode(_route("r2")))
    report = Report(
        iteration=0,
        agent_id="r1",
        epoch=0,
        outcome="idle",
        distance_m=0,
        total_distance_m=0,
        last_map_seq=-1,
        x_m=0,
        y_m=0,
    )
    port.deliver(ROUTE_KEY, codec.encode(report))
    agent.loop.drain()
    agent._tick()
    assert port.puts == [] and not agent.engaged
    assert agent.stats.rejected == {"ProtocolError": 1, "UnknownMessageError": 1}


def test_run_follows_the_route_then_leaves_on_done() -> None:
    """A full handshake: ready, route, report, done from the coordinator, done from the agent."""
    port = FakePort()
    done = codec.encode(CoordStatus(iteration=0, state="done"))

    def on_put(key: str, payload: bytes) -> None:
        if key.endswith("/status") and codec.decode(payload, AgentStatus).state == "ready":
            port.deliver(ROUTE_KEY, codec.encode(_route()))
        elif key.endswith("/inspection-report"):
            port.deliver("tandem/f/coord/status", done)

    port.on_put = on_put
    agent = InspectionAgent(
        port, AgentConfig(agent_id="r1", kind="mav", fleet="f"), vehicle=_Jumper(), camera=_Camera()
    )
    stats = agent.run()
    states = [s.state for s in port.sent("/status", AgentStatus)]
    assert states == ["ready", "done"] and stats.iterations == 1
    assert {s.kind for s in port.sent("/status", AgentStatus)} == {"mav"}
