"""An agent's planning authority (issue 11): a stale leader's order is rejected and counted."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pytest

from agents.authority import PlanningAuthority
from agents.backend import VehiclePose
from agents.base import AgentConfig
from agents.explorer import ExplorerAgent
from agents.mav import MavAgent
from gridmap.elevated import ElevatedObservation
from gridmap.planning import GridPathPlanner
from protocol import codec
from protocol.errors import ConflictingIssuerError, StaleEpochError
from protocol.grid import FREE, GridGeometry
from protocol.messages import AgentStatus, Assignment, Report, TeamMembership
from tests.protocol.fake_port import FakePort

GEOMETRY = GridGeometry(width=8, height=8, resolution_m=0.5)
TEAMS = "tandem/f/coord/teams"


class _Vehicle:
    """Jumps to the end of each path it is given, and remembers the paths."""

    def __init__(self) -> None:
        self.xy = (0.75, 0.75)
        self.driven: list[list[tuple[float, float]]] = []

    def pose(self) -> VehiclePose:
        return VehiclePose(x_m=self.xy[0], y_m=self.xy[1], yaw_rad=0.0, t_s=0.0)

    def move_along(
        self, path_xy: Sequence[tuple[float, float]], *, max_distance_m: float
    ) -> list[VehiclePose]:
        self.driven.append([(float(x), float(y)) for x, y in path_xy])
        self.xy = path_xy[-1]
        return [VehiclePose(x_m=self.xy[0], y_m=self.xy[1], yaw_rad=0.0, t_s=1.0)]


class _Free:
    """A floor sensor that sees every cell free."""

    geometry = GEOMETRY

    def observe(
        self, x_m: float, y_m: float, yaw_rad: float
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int8]]:
        return np.arange(GEOMETRY.size, dtype=np.int64), np.full(GEOMETRY.size, FREE, np.int8)


class _NoSurface:
    """An elevated sensor that reads nothing."""

    geometry = GEOMETRY

    def observe(self, x_m: float, y_m: float, z_m: float, yaw_rad: float) -> ElevatedObservation:
        return ElevatedObservation.empty(GEOMETRY)


def _order(
    agent: str,
    iteration: int,
    issuer: str,
    epoch: int,
    *,
    path: list[tuple[float, float]] | None = None,
    role: str = "explore",
) -> Assignment:
    if path is None:
        return Assignment(
            iteration=iteration, agent_id=agent, has_goal=False, issuer=issuer, epoch=epoch
        )
    return Assignment(
        iteration=iteration,
        agent_id=agent,
        has_goal=True,
        issuer=issuer,
        epoch=epoch,
        goal_x_m=path[-1][0],
        goal_y_m=path[-1][1],
        role=role,
        path_xy=np.array(path, dtype=np.float32),
    )


def _explorer(port: FakePort) -> tuple[ExplorerAgent, _Vehicle]:
    vehicle = _Vehicle()
    config = AgentConfig(agent_id="u1", fleet="f", query_timeout_s=0.05)
    agent = ExplorerAgent(
        port, config, vehicle=vehicle, sensor=_Free(), planner=GridPathPlanner(0.0)
    )
    agent._wire()
    agent.loop.subscribe(TEAMS, agent._take_membership)  # as run() does
    return agent, vehicle


def _membership(iteration: int, epoch: int, issuer: str) -> TeamMembership:
    return TeamMembership(
        iteration=iteration,
        epoch=epoch,
        team_ids=np.array([0], dtype=np.uint32),
        leaders=("u2",),
        issuers=(issuer,),
        agents=("u2", "u1"),
        team_of=np.array([0, 0], dtype=np.uint32),
    )


CENTRE_PATH = [(0.75, 2.25), (2.25, 2.25)]
LEADER_PATH = [(3.25, 0.75), (3.25, 3.25)]


def _send(port: FakePort, agent: ExplorerAgent, order: Assignment) -> None:
    port.deliver("tandem/f/agent/u1/assign", codec.encode(order))
    agent.loop.drain()


def test_a_stale_leaders_order_after_hand_back_is_rejected_and_counted() -> None:
    """After the centre's epoch-2 order, the leader's late epoch-1 order is rejected as
    StaleEpochError and counted; the agent drives the centre's goal, not the leader's."""
    port = FakePort()
    agent, vehicle = _explorer(port)
    _send(port, agent, _order("u1", 3, "u2", 1))  # the leader's order while it led
    agent._tick()
    _send(port, agent, _order("u1", 4, "coord", 2, path=CENTRE_PATH))  # hand-back to the centre
    _send(port, agent, _order("u1", 5, "u2", 1, path=LEADER_PATH))  # the leader's, late
    assert agent.stats.rejected == {"StaleEpochError": 1}
    pending = agent._pending
    assert pending is not None and (pending.iteration, pending.issuer) == (4, "coord")
    agent._tick()
    assert vehicle.driven == [[(0.75, 0.75), *CENTRE_PATH]]
    assert [r.iteration for r in port.sent("/report", Report)] == [3, 4]
    assert (agent.authority.epoch, agent.authority.issuer) == (2, "coord")


def test_another_issuer_in_the_accepted_epoch_is_rejected() -> None:
    """An order of the accepted epoch from another planner is a ConflictingIssuerError; the
    pending order of the accepted planner stays."""
    port = FakePort()
    agent, _ = _explorer(port)
    _send(port, agent, _order("u1", 4, "coord", 2, path=CENTRE_PATH))
    _send(port, agent, _order("u1", 5, "u2", 2, path=LEADER_PATH))
    assert agent.stats.rejected == {"ConflictingIssuerError": 1}
    assert agent._pending is not None and agent._pending.iteration == 4


def test_a_newer_epoch_takes_over_from_the_old_planner() -> None:
    """An order of a higher epoch from a new planner (a hand-over to a leader) is taken."""
    port = FakePort()
    agent, _ = _explorer(port)
    _send(port, agent, _order("u1", 4, "coord", 2))
    agent._tick()
    _send(port, agent, _order("u1", 5, "u2", 3, path=LEADER_PATH))
    assert not agent.stats.rejected
    assert agent._pending is not None and agent._pending.issuer == "u2"


def test_the_status_reports_the_authority_and_team() -> None:
    """The agent's status carries the authority it takes orders from and its team."""
    port = FakePort()
    agent, _ = _explorer(port)
    port.deliver(TEAMS, codec.encode(_membership(0, 2, "coord")))
    agent.loop.drain()
    agent.publish_status("ready")
    (status,) = port.sent("/status", AgentStatus)
    assert (status.planner_epoch, status.planner_issuer, status.team) == (2, "coord", 0)
    assert agent.stats.team == 0


def test_a_membership_handing_back_retires_the_leader_before_the_first_new_order() -> None:
    """A membership of a newer epoch naming the centre makes the old leader's order stale
    before any order of that epoch came."""
    port = FakePort()
    agent, _ = _explorer(port)
    _send(port, agent, _order("u1", 3, "u2", 1))
    agent._tick()
    port.deliver(TEAMS, codec.encode(_membership(4, 2, "coord")))
    agent.loop.drain()
    _send(port, agent, _order("u1", 4, "u2", 1, path=LEADER_PATH))
    assert agent.stats.rejected == {"StaleEpochError": 1} and agent._pending is None


def test_a_stale_order_leaves_the_mav_in_its_mode() -> None:
    """A MAV that took the centre's epoch-2 hold rejects the old leader's epoch-1 "active"
    order: it stays passive with nothing pending."""
    port = FakePort()
    config = AgentConfig(agent_id="m1", kind="mav", fleet="f", query_timeout_s=0.05)
    mav = MavAgent(
        port,
        config,
        vehicle=_Vehicle(),
        sensor=_NoSurface(),
        planner=GridPathPlanner(0.0),
        altitude_m=1.5,
    )
    mav._wire()
    port.deliver("tandem/f/agent/m1/assign", codec.encode(_order("m1", 4, "coord", 2)))
    mav.loop.drain()
    mav._tick()
    late = _order("m1", 5, "u2", 1, path=LEADER_PATH, role="active")
    port.deliver("tandem/f/agent/m1/assign", codec.encode(late))
    mav.loop.drain()
    assert mav.stats.rejected == {"StaleEpochError": 1}
    assert mav._pending is None and mav.mode == "passive"


def test_authority_keeps_the_highest_epoch() -> None:
    """Orders raise the authority; older epochs and same-epoch strangers raise errors."""
    authority = PlanningAuthority("u1")
    authority.admit(_order("u1", 0, "coord", 0))
    authority.admit(_order("u1", 1, "u2", 1))
    authority.admit(_order("u1", 2, "u2", 1))
    with pytest.raises(StaleEpochError):
        authority.admit(_order("u1", 3, "coord", 0))
    with pytest.raises(ConflictingIssuerError):
        authority.admit(_order("u1", 3, "coord", 1))
    assert (authority.epoch, authority.issuer) == (1, "u2")


def test_an_old_or_foreign_membership_changes_nothing() -> None:
    """A membership of an older epoch than the accepted, or not naming the agent, is ignored."""
    authority = PlanningAuthority("u1")
    authority.take_membership(_membership(5, 3, "coord"))
    authority.take_membership(_membership(6, 2, "u2"))
    stranger = PlanningAuthority("u9")
    stranger.take_membership(_membership(5, 3, "coord"))
    assert (authority.epoch, authority.issuer, authority.team_id) == (3, "coord", 0)
    assert authority.team is not None and authority.team.iteration == 5
    assert (stranger.epoch, stranger.team) == (-1, None)
