"""A coordinator standing in for the centre (issue 11): when it hands back, what it issues."""

from __future__ import annotations

import threading
from collections.abc import Callable

from coordinator.allocation import NearestAllocator
from coordinator.services.exploration import (
    AgentRecord,
    CoordinatorConfig,
    ExplorationCoordinator,
)
from coordinator.services.orders import RESEND_AFTER_S
from coordinator.services.stand_in import StandInRole
from protocol import codec
from protocol.grid import GridGeometry
from protocol.messages import AgentStatus, Assignment, Report, TeamMembership
from tests.coordinator.services.test_exploration import _report
from tests.protocol.fake_port import FakePort

GEOMETRY = GridGeometry(width=4, height=4, resolution_m=0.5)


def _pump(until: Callable[[], bool], timeout_s: float) -> bool:
    return until()


def test_a_stand_in_plans_while_nobody_else_does() -> None:
    """No central token, no lower standby token, its host still there: it keeps planning."""
    role = StandInRole("ugv3", fleet="f")
    role.standby.join("ugv3", "z3")
    role.standby.join("ugv10", "z10")  # natural order: ugv10 is higher than ugv3
    assert not role.handed_back() and role.reason == ""


def test_the_centre_coming_back_ends_the_stand_in() -> None:
    """The central coordinator's token reappearing hands the team back, and says why."""
    role = StandInRole("ugv3", fleet="f")
    role.central.join("coord", "zc")
    assert role.handed_back() and "central coordinator is back" in role.reason


def test_a_lower_standby_takes_the_team() -> None:
    """Two cut-off teams meet again without the centre: the lower UGV id's stand-in plans."""
    role = StandInRole("ugv3", fleet="f")
    role.standby.join("ugv2", "z2")
    assert role.handed_back() and role.reason.startswith("ugv2 ")


def test_the_host_closing_its_pipe_ends_the_stand_in() -> None:
    """The host agent ended (or asked): the stand-in hands back."""
    gone = threading.Event()
    role = StandInRole("ugv3", fleet="f", host_gone=gone)
    assert not role.handed_back()
    gone.set()
    assert role.handed_back() and "its host" in role.reason


def test_a_team_with_nothing_left_completes_only_if_the_centre_stays_away() -> None:
    """waited(): False (the run is complete) while nobody came; True once the centre is back."""
    role = StandInRole("ugv1", fleet="f")
    role.stopped(lambda: False)
    assert role.waited(_pump, 0.0) is False
    role.central.join("coord", "zc")
    assert role.waited(_pump, 0.0) is True


def test_a_stand_in_speaks_in_its_hosts_name() -> None:
    """Its token, its map broadcasts and its membership's issuer are its host's id."""
    port = FakePort()
    config = CoordinatorConfig(fleet="f", stand_in_for="ugv2", map_wait_s=0.05)
    coord = ExplorationCoordinator(port, config, GEOMETRY, NearestAllocator())
    coord._declare()
    assert "tandem/f/alive/coordinator/ugv2/z0" in port.tokens
    assert coord.broadcast.floor.sender == "ugv2"
    issuer_of, _ = coord.teams.authorise(0, None, {"ugv2": "ugv", "ugv3": "ugv"})
    assert issuer_of == {"ugv2": "ugv2", "ugv3": "ugv2"}
    membership = port.sent("/coord/teams", TeamMembership)[-1]
    assert membership.issuers == ("ugv2",)


def test_a_stand_in_that_hands_back_says_nothing_to_the_agents() -> None:
    """Handed back before its first iteration: its run ends without a "done" status."""
    port = FakePort()
    gone = threading.Event()
    gone.set()
    config = CoordinatorConfig(fleet="f", stand_in_for="ugv2", join_timeout_s=0.2)
    coord = ExplorationCoordinator(port, config, GEOMETRY, NearestAllocator(), host_gone=gone)
    result = coord.run()
    assert not result.completed and result.stopped == "handed_back"
    assert not [k for k, _ in port.puts if k == "tandem/f/coord/status"]


# -- the centre taking its team back -------------------------------------------------------


def _ready(planner_epoch: int, issuer: str) -> AgentStatus:
    return AgentStatus(
        agent_id="u1",
        kind="ugv",
        state="ready",
        epoch=3,
        stamp_s=0.0,
        x_m=0.0,
        y_m=0.0,
        zid="za",
        planner_epoch=planner_epoch,
        planner_issuer=issuer,
    )


def test_an_order_re_sent_after_a_stand_in_goes_out_above_its_epoch() -> None:
    """The centre back from an outage re-sends its order in flight: the agent took the
    stand-in's epoch 1 meanwhile, so the copy goes out in the epoch the centre went to (2),
    not in 0, which the agent would reject as stale; copies to an agent that holds the
    centre's own epoch keep theirs."""
    now = [0.0]
    port = FakePort()
    coord = ExplorationCoordinator(
        port, CoordinatorConfig(fleet="f"), GEOMETRY, NearestAllocator(), clock=lambda: now[0]
    )
    coord._declare()
    port.join("tandem/f/alive/agent/u1/za")
    port.deliver("tandem/f/agent/u1/status", codec.encode(_ready(0, "coord")))
    coord.loop.drain()
    order = Assignment(iteration=4, agent_id="u1", has_goal=False, issuer="coord", epoch=0)
    coord.orders.sent = {"u1": (order, 0.0)}
    now[0] = RESEND_AFTER_S * 2
    port.deliver("tandem/f/agent/u1/status", codec.encode(_ready(0, "coord")))
    coord.loop.drain()
    now[0] = RESEND_AFTER_S * 4
    port.deliver("tandem/f/agent/u1/status", codec.encode(_ready(1, "ugv1")))
    coord.loop.drain()
    copies = port.sent("/assign", Assignment)
    assert [(c.iteration, c.epoch) for c in copies] == [(4, 0), (4, 2)]


def test_a_report_of_another_planners_iteration_of_the_same_number_counts() -> None:
    """Reports are told apart by iteration and stamp: the centre's iteration 9 is counted
    after the stand-in's iteration 9 (another drive); an identical copy is not."""
    record = AgentRecord(agent_id="u1", epoch=3)

    def report(stamp_s: float) -> Report:
        return codec.decode(_report(9, stamp_s, stamp_s), Report)

    assert record.take_report(report(10.0)) is not None
    assert record.take_report(report(10.0)) is None
    assert record.take_report(report(14.0)) is not None


def test_a_stand_in_that_handed_back_waits_for_no_report() -> None:
    """Its host ended mid-iteration: the report wait ends at once (the team is the centre's
    now), where the centre would still wait for the live agent's report."""
    gone = threading.Event()
    config = CoordinatorConfig(fleet="f", stand_in_for="ugv2")
    coord = ExplorationCoordinator(FakePort(), config, GEOMETRY, NearestAllocator(), host_gone=gone)
    coord.agents["u1"] = AgentRecord(agent_id="u1", epoch=3)
    coord.loop.presence.join("u1", "z")
    assert not coord._reported({"u1"})
    gone.set()
    assert coord._reported({"u1"})
