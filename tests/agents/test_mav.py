"""The MAV agent against a fake bus port: elevated deltas, the air map, roles and fallbacks."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt
import pytest

from agents.backend import VehiclePose
from agents.base import AgentConfig
from agents.errors import AgentConfigError
from agents.mav import MavAgent, air_cells, elevated_cells
from gridmap.elevated import ElevatedObservation
from gridmap.planning import GridPathPlanner
from protocol import codec
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from protocol.messages import DETECTED, Assignment, MapDelta, Pose, Report
from tests.protocol.fake_port import FakePort

GEOMETRY = GridGeometry(width=10, height=6, resolution_m=0.5)
COORD_MAP = "tandem/f/coord/map"
COORD_ELEVATED = "tandem/f/coord/elevated"
ELEVATED_SNAPSHOT = "tandem/f/coord/elevated/snapshot"
START = (0.75, 1.25)  # cell (1, 2)


def _cell(ix: int, iy: int) -> int:
    return iy * GEOMETRY.width + ix


def _observation(
    indices: Sequence[int], states: Sequence[int], detected: Sequence[int]
) -> ElevatedObservation:
    states_arr = np.array(states, dtype=np.int8)
    return ElevatedObservation(
        geometry=GEOMETRY,
        indices=np.array(indices, dtype=np.int64),
        states=states_arr,
        heights_m=np.where(states_arr == 100, 0.75, 0.0).astype(np.float32),
        detected=np.array(detected, dtype=np.int64),
    )


class _Flyer:
    """A vehicle that jumps to the end of each path it is given and remembers the paths."""

    def __init__(self) -> None:
        self.xy = START
        self.paths: list[list[tuple[float, float]]] = []
        self.limits: list[float] = []

    def pose(self) -> VehiclePose:
        return VehiclePose(x_m=self.xy[0], y_m=self.xy[1], yaw_rad=0.0, t_s=0.0)

    def move_along(
        self, path_xy: Sequence[tuple[float, float]], *, max_distance_m: float
    ) -> list[VehiclePose]:
        self.paths.append(list(path_xy))
        self.limits.append(max_distance_m)
        self.xy = path_xy[-1]
        return [VehiclePose(x_m=self.xy[0], y_m=self.xy[1], yaw_rad=0.0, t_s=1.0, travelled_m=3.5)]


class _Sensors:
    """An elevated sensor giving one fixed reading, remembering the altitudes it was read at."""

    geometry = GEOMETRY

    def __init__(self, reading: ElevatedObservation | None = None) -> None:
        self.reading = reading or ElevatedObservation.empty(GEOMETRY)
        self.altitudes: list[float] = []

    def observe(self, x_m: float, y_m: float, z_m: float, yaw_rad: float) -> ElevatedObservation:
        self.altitudes.append(z_m)
        return self.reading


class _Planner(GridPathPlanner):
    """The grid planner, remembering the maps it planned on."""

    def __init__(self) -> None:
        super().__init__(0.0)
        self.maps: list[npt.NDArray[np.int8]] = []

    def plan(
        self,
        cells: npt.NDArray[np.int8],
        geometry: GridGeometry,
        start_xy: tuple[float, float],
        goal_xy: tuple[float, float],
    ) -> list[tuple[float, float]] | None:
        self.maps.append(np.array(cells))
        return super().plan(cells, geometry, start_xy, goal_xy)


def _mav(
    port: FakePort, sensors: _Sensors | None = None, planner: _Planner | None = None
) -> MavAgent:
    config = AgentConfig(agent_id="m1", kind="mav", fleet="f", query_timeout_s=0.05)
    agent = MavAgent(
        port,
        config,
        vehicle=_Flyer(),
        sensor=sensors or _Sensors(),
        planner=planner or _Planner(),
        altitude_m=1.5,
    )
    agent._wire()
    return agent


def _coord(layer: str, cells: dict[int, int], *, seq: int = 0, snapshot: bool = True) -> MapDelta:
    """A coordinator map: every cell FREE (floor) or NO_SURFACE (elevated) but ``cells``."""
    values = np.zeros(GEOMETRY.size, dtype=np.int8)
    for i, v in cells.items():
        values[i] = v
    return MapDelta(
        agent_id="coord",
        epoch=0,
        seq=seq,
        layer=layer,  # type: ignore[arg-type]
        geometry=GEOMETRY,
        indices=np.arange(GEOMETRY.size, dtype=np.uint32),
        values=values,
        snapshot=snapshot,
    )


def _order(
    path: Sequence[tuple[float, float]],
    *,
    role: str = "active",
    map_seq: int = 0,
    max_distance_m: float = 0.0,
) -> Assignment:
    return Assignment(
        iteration=0,
        agent_id="m1",
        has_goal=True,
        issuer="coord",
        epoch=0,
        goal_x_m=path[-1][0],
        goal_y_m=path[-1][1],
        map_seq=map_seq,
        role=role,
        max_distance_m=max_distance_m,
        path_xy=np.array(path, dtype=np.float32),
    )


def _answers(replies: dict[str, list[bytes]]) -> Callable[[str], list[bytes]]:
    return lambda selector: replies.get(selector, [])


ROW2 = [(0.75, 1.25), (4.25, 1.25)]  # cells (1, 2) .. (8, 2)
DESK = {_cell(4, 2): OCCUPIED, _cell(5, 2): OCCUPIED}  # what a UGV's laser makes of a desk


def test_readings_become_the_four_elevated_values() -> None:
    """Depth SURFACE -> 100, NO_SURFACE -> 0, sonar-detected and not SURFACE -> 50, by max."""
    obs = _observation([1, 2, 3, 7], [0, 100, 0, 100], detected=[2, 3, 5])
    idx, values = elevated_cells(obs)
    assert idx.tolist() == [1, 2, 3, 5, 7]
    assert values.tolist() == [0, 100, DETECTED, DETECTED, 100]


def test_the_mav_publishes_elevated_deltas_and_answers_an_elevated_resync() -> None:
    """Its first delta is of layer "elevated" with 0/50/100 where it saw, nothing elsewhere;
    its resync answers that map; its pose carries its altitude."""
    port = FakePort()
    sensors = _Sensors(_observation([11, 12, 13], [0, 100, 0], detected=[13, 30]))
    agent = _mav(port, sensors)
    agent._start()
    (delta,) = port.sent("/m1/map", MapDelta)
    assert delta.layer == "elevated" and delta.agent_id == "m1" and delta.seq == 0
    assert dict(zip(delta.indices.tolist(), delta.values.tolist(), strict=True)) == {
        11: 0,
        12: 100,
        13: DETECTED,
        30: DETECTED,
    }
    assert int((agent.own_cells == UNKNOWN).sum()) == GEOMETRY.size - 4
    assert sensors.altitudes == [1.5]
    reply = port.ask("tandem/f/agent/m1/map/resync")
    agent.loop.drain()
    snap = codec.decode(reply.replies[0], MapDelta)
    assert snap.snapshot and snap.layer == "elevated" and snap.indices.size == 4
    agent._execute(_order(ROW2))
    assert [p.z_m for p in port.sent("/m1/pose", Pose)] == [1.5]


def test_air_map_walls_are_occupied_floor_not_known_elevated() -> None:
    """OCCUPIED floor is a wall unless elevated >= DETECTED (a desk: free air); unknown stays."""
    floor = np.array([[OCCUPIED, OCCUPIED, OCCUPIED, FREE, UNKNOWN]], dtype=np.int8)
    elevated = np.array([[UNKNOWN, 0, DETECTED, 100, UNKNOWN]], dtype=np.int8)
    assert air_cells(floor, elevated).tolist() == [[OCCUPIED, OCCUPIED, FREE, FREE, UNKNOWN]]


def test_the_coordinators_path_over_a_known_desk_is_flown_at_once() -> None:
    """A path across a desk the elevated broadcast knows is clear on the air map: the MAV
    flies it without waiting for the floor broadcast the plan names, and plans nothing."""
    port = FakePort()
    planner = _Planner()
    agent = _mav(port, planner=planner)
    port.deliver(COORD_MAP, codec.encode(_coord("floor", DESK)))
    port.deliver(COORD_ELEVATED, codec.encode(_coord("elevated", {_cell(4, 2): 100})))
    port.deliver(COORD_ELEVATED, codec.encode(_coord("elevated", {_cell(5, 2): 50}, seq=1)))
    port.deliver("tandem/f/agent/m1/assign", codec.encode(_order(ROW2, map_seq=3)))
    agent.loop.drain()
    agent._tick()
    assert [r.outcome for r in port.sent("/report", Report)] == ["reached"]
    assert agent.vehicle.paths == [[START, *ROW2]]  # type: ignore[attr-defined]
    assert planner.maps == [] and port.queries == []


def test_a_desk_the_mav_has_not_heard_of_yet_is_read_from_the_elevated_snapshot() -> None:
    """Without the elevated broadcast the desk is a wall: the MAV waits for the plan's maps,
    fetches the elevated snapshot, finds the path clear after all and flies it."""
    elevated = codec.encode(_coord("elevated", {_cell(4, 2): 100, _cell(5, 2): 100}))
    port = FakePort(answer=_answers({ELEVATED_SNAPSHOT: [elevated]}))
    planner = _Planner()
    agent = _mav(port, planner=planner)
    port.deliver(COORD_MAP, codec.encode(_coord("floor", DESK)))
    port.deliver("tandem/f/agent/m1/assign", codec.encode(_order(ROW2)))
    agent.loop.drain()
    agent._tick()
    assert port.queries == [ELEVATED_SNAPSHOT]
    assert agent.vehicle.paths == [[START, *ROW2]]  # type: ignore[attr-defined]
    assert planner.maps == []


def test_a_wall_across_the_path_makes_the_mav_wait_for_the_map_and_replan() -> None:
    """A wall (OCCUPIED floor, no surface) across the path: the MAV waits for the floor
    broadcast the plan was made on, then plans on its air map (walls block, desks do not)
    and flies around the wall and over the desk."""
    wall = {_cell(3, iy): OCCUPIED for iy in range(4)}
    desk = {_cell(6, iy): OCCUPIED for iy in range(6)}  # from wall to wall: flown over
    port = FakePort()
    planner = _Planner()
    agent = _mav(port, planner=planner)
    port.deliver(COORD_MAP, codec.encode(_coord("floor", {**wall, **desk})))
    port.deliver(COORD_ELEVATED, codec.encode(_coord("elevated", dict.fromkeys(desk, 100))))
    port.deliver("tandem/f/agent/m1/assign", codec.encode(_order(ROW2, map_seq=1)))
    agent.loop.drain()
    agent._tick()
    assert port.sent("/report", Report) == [] and planner.maps == []  # waiting for seq 1
    port.deliver(COORD_MAP, codec.encode(_coord("floor", {**wall, **desk}, seq=1)))
    agent.loop.drain()
    agent._tick()
    assert [r.outcome for r in port.sent("/report", Report)] == ["reached"]
    assert port.queries == [ELEVATED_SNAPSHOT]  # the plan's elevated layer, then the plan
    (plan_map,) = planner.maps
    assert all(plan_map.flat[i] == OCCUPIED for i in wall)
    assert all(plan_map.flat[i] == FREE for i in desk)
    (flown,) = agent.vehicle.paths  # type: ignore[attr-defined]
    cells = {GEOMETRY.world_to_cell(x, y) for x, y in flown}
    assert not cells & {(3, iy) for iy in range(4)} and flown[-1] == ROW2[-1]


def test_an_unknown_role_is_rejected() -> None:
    """An order with a goal and a role other than active/follow/recall is counted, not taken;
    a hold (no goal) is taken whatever its role."""
    port = FakePort()
    agent = _mav(port)
    port.deliver("tandem/f/agent/m1/assign", codec.encode(_order(ROW2, role="explore")))
    agent.loop.drain()
    assert agent._pending is None and agent.stats.rejected == {"ProtocolError": 1}
    hold = Assignment(iteration=1, agent_id="m1", has_goal=False, issuer="coord", epoch=0)
    port.deliver("tandem/f/agent/m1/assign", codec.encode(hold))
    agent.loop.drain()
    assert agent._pending is not None


def test_modes_follow_the_roles() -> None:
    """Passive at the start; active on an "active" order; passive after a recall reached or
    a "follow" order; a hold changes nothing."""
    port = FakePort()
    agent = _mav(port)
    modes = [agent.mode]
    for role in ("active", "recall", "active", "follow"):
        pose = agent.vehicle.pose()
        agent._execute(_order(ROW2, role=role), [(pose.x_m, pose.y_m), *ROW2])
        modes.append(agent.mode)
    agent._execute(Assignment(iteration=0, agent_id="m1", has_goal=False, issuer="coord", epoch=0))
    modes.append(agent.mode)
    assert modes == ["passive", "active", "passive", "active", "passive", "passive"]


def test_the_air_map_read_by_a_window_is_that_window_of_the_whole_air_map() -> None:
    """The path check's window of the plan map is the same box of the whole air map."""
    rng = np.random.default_rng(3)
    values = np.array([UNKNOWN, FREE, OCCUPIED], dtype=np.int8)
    floor = values[rng.integers(0, 3, GEOMETRY.size)]
    elevated = np.array([UNKNOWN, 0, DETECTED, 100], dtype=np.int8)[
        rng.integers(0, 4, GEOMETRY.size)
    ]
    port = FakePort()
    agent = _mav(port, _Sensors(_observation(range(0, 60, 3), [100, 0] * 10, detected=[7, 8])))
    port.deliver(COORD_MAP, codec.encode(_coord("floor", dict(enumerate(floor.tolist())))))
    port.deliver(
        COORD_ELEVATED, codec.encode(_coord("elevated", dict(enumerate(elevated.tolist()))))
    )
    agent.loop.drain()
    agent._sense([agent.vehicle.pose()])
    whole = air_cells(agent.coord_map.cells, agent.elevated_cells)
    assert bool((agent.own_cells != UNKNOWN).any()) and bool((whole == OCCUPIED).any())
    np.testing.assert_array_equal(agent._plan_map(), whole)
    np.testing.assert_array_equal(agent._plan_window(slice(1, 5), slice(2, 9)), whole[1:5, 2:9])


def test_a_lost_elevated_broadcast_fetches_the_elevated_snapshot() -> None:
    """An elevated broadcast past a missing one is not joined: the snapshot is fetched."""
    snap = codec.encode(_coord("elevated", {_cell(2, 2): 100}, seq=4))
    port = FakePort(answer=_answers({ELEVATED_SNAPSHOT: [snap]}))
    agent = _mav(port)
    port.deliver(COORD_ELEVATED, codec.encode(_coord("elevated", {}, seq=0)))
    port.deliver(COORD_ELEVATED, codec.encode(_coord("elevated", {}, seq=2, snapshot=False)))
    agent.loop.drain()
    assert port.queries == [ELEVATED_SNAPSHOT]
    assert agent.coord_elevated.fused_through("coord") == 4
    assert int(agent.elevated_cells[2, 2]) == 100


def test_a_floor_delta_on_the_elevated_key_is_rejected() -> None:
    """The elevated replica takes only elevated deltas from the coordinator."""
    port = FakePort()
    agent = _mav(port)
    port.deliver(COORD_ELEVATED, codec.encode(_coord("floor", {})))
    agent.loop.drain()
    assert agent.stats.rejected == {"MapMismatchError": 1}


@pytest.mark.parametrize(
    ("kind", "altitude_m", "message"),
    [("ugv", 1.5, "kind 'mav'"), ("mav", 0.0, "altitude_m"), ("mav", float("nan"), "altitude_m")],
)
def test_a_bad_mav_config_is_refused(kind: str, altitude_m: float, message: str) -> None:
    """A MavAgent needs kind "mav" and a finite altitude > 0."""
    config = AgentConfig(agent_id="m1", kind=kind, fleet="f")  # type: ignore[arg-type]
    with pytest.raises(AgentConfigError, match=message):
        MavAgent(
            FakePort(),
            config,
            vehicle=_Flyer(),
            sensor=_Sensors(),
            planner=_Planner(),
            altitude_m=altitude_m,
        )


def test_the_mav_flies_as_far_as_the_order_says() -> None:
    """An order's max_distance_m (an active MAV's whole flight) bounds the drive; 0 means the
    agent's own horizon."""
    port = FakePort()
    agent = _mav(port)
    port.deliver(COORD_MAP, codec.encode(_coord("floor", {})))
    agent.loop.drain()
    agent._execute(_order(ROW2, max_distance_m=42.0), [START, *ROW2])
    agent._execute(_order(ROW2), [ROW2[-1], *ROW2])
    assert agent.vehicle.limits == [42.0, agent.config.horizon_m]  # type: ignore[attr-defined]
