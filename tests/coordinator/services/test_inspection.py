"""The inspection coordinator's owner loop against a fake bus port, without Zenoh."""

from __future__ import annotations

import numpy as np
import pytest

from coordinator.errors import CoordinatorError
from coordinator.services.inspection import InspectionCoordinator, InspectionServiceConfig
from protocol import codec
from protocol.messages import AgentStatus, CoordStatus, InspectionReport, Report, Route
from tests.protocol.fake_port import FakePort

ROBOTS = ("robot1", "robot2")


def _route(agent: str) -> Route:
    return Route(
        plan_id=0,
        agent_id=agent,
        path_xy=np.array([[0.0, 0.0], [3.0, 4.0]]),
        stops=np.array([1], dtype=np.uint32),
        stop_yaw_rad=np.array([0.0]),
        stop_ids=np.array([0], dtype=np.uint32),
    )


def _ready(agent: str) -> bytes:
    return codec.encode(
        AgentStatus(agent_id=agent, kind="mav", state="ready", epoch=1, stamp_s=0, x_m=0, y_m=0)
    )


def _report(agent: str, seen: list[int]) -> bytes:
    return codec.encode(
        InspectionReport(
            plan_id=0,
            agent_id=agent,
            epoch=1,
            distance_m=5.0,
            x_m=3.0,
            y_m=4.0,
            seen_ids=np.array(seen, dtype=np.uint32),
        )
    )


class Fleet:
    """Plays the robots: they join once the coordinator is wired, report on their route,
    and leave on "done"."""

    def __init__(self, *, silent: frozenset[str] = frozenset()) -> None:
        self.silent = silent
        self.port = FakePort(on_put=self.on_put, on_token=self.on_token)

    def on_token(self, key: str) -> None:
        for agent in ROBOTS:
            self.port.join(f"tandem/f/alive/agent/{agent}/z{agent}")
            self.port.deliver(f"tandem/f/agent/{agent}/status", _ready(agent))

    def on_put(self, key: str, payload: bytes) -> None:
        agent = key.split("/")[3]
        if key.endswith("/route") and agent not in self.silent:
            # An exploration report on the inspection stream is refused, the real one taken.
            report = Report(
                iteration=0,
                agent_id=agent,
                epoch=1,
                outcome="reached",
                distance_m=1,
                total_distance_m=1,
                last_map_seq=-1,
                x_m=0,
                y_m=0,
            )
            self.port.deliver(f"tandem/f/agent/{agent}/inspection-report", codec.encode(report))
            self.port.deliver(f"tandem/f/agent/{agent}/inspection-report", _report(agent, [1, 2]))
        elif key.endswith("/route"):
            self.port.leave(f"tandem/f/alive/agent/{agent}/z{agent}")
        elif key == "tandem/f/coord/status" and codec.decode(payload, CoordStatus).state == "done":
            for robot in ROBOTS:
                self.port.leave(f"tandem/f/alive/agent/{robot}/z{robot}")


def _service(fleet: Fleet, join_timeout_s: float = 5.0) -> InspectionCoordinator:
    config = InspectionServiceConfig(fleet="f", join_timeout_s=join_timeout_s, report_timeout_s=5)
    return InspectionCoordinator(fleet.port, config, {a: _route(a) for a in ROBOTS})


def test_every_route_is_sent_on_its_own_stream_and_reports_are_collected() -> None:
    """Each robot gets its Route on agent/<id>/route; its InspectionReport is its outcome."""
    fleet = Fleet()
    run = _service(fleet).run()
    assert [k for k, _ in fleet.port.puts if k.endswith("/route")] == [
        "tandem/f/agent/robot1/route",
        "tandem/f/agent/robot2/route",
    ]
    assert all(o.reported and o.travelled_m == 5.0 for o in run.robots.values())
    assert run.seen == frozenset({1, 2})
    assert run.robots["robot1"].planned_m == pytest.approx(5.0)
    assert run.rejected == {"UnknownMessageError": 2}


def test_a_robot_that_leaves_is_not_waited_for() -> None:
    """A robot whose token goes before it reports ends the wait without an outcome."""
    fleet = Fleet(silent=frozenset({"robot2"}))
    run = _service(fleet).run()
    assert run.robots["robot1"].reported and not run.robots["robot2"].reported


def test_missing_robots_fail_the_join() -> None:
    """If the robots never say ready, the join wait ends with a CoordinatorError naming them."""
    port = FakePort()
    config = InspectionServiceConfig(fleet="f", join_timeout_s=0.1)
    service = InspectionCoordinator(port, config, {"robot1": _route("robot1")})
    with pytest.raises(CoordinatorError, match="robot1"):
        service.run()
