"""The seeded office instances of ``bench_team_mode.py`` (a): 40 UGVs + 20 MAVs, their maps.

A floor of 160 m x 100 m (0.2 m cells; 8 x 5 rooms of 20 m with 2 m doors, desks in the
rooms), 40 UGVs in 6 groups around random places and 20 passive MAVs, MAV i with UGV i. Each
agent's own map is what an 8 m laser (1 degree rays, stopped by walls and desks) saw from
where it is and from two earlier places up to 4 m away; desks it saw are DETECTED on its
elevated layer.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from coordinator.iteration_plan import RobotState
from coordinator.team_problem import MavStatus
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from protocol.messages.mapping import DETECTED

__all__ = ["GEOMETRY", "HEIGHT_M", "N_MAV", "N_UGV", "WIDTH_M", "Grid", "Maps", "instance"]

RESOLUTION_M = 0.2
WIDTH_M, HEIGHT_M = 160.0, 100.0
GEOMETRY = GridGeometry(
    width=round(WIDTH_M / RESOLUTION_M), height=round(HEIGHT_M / RESOLUTION_M),
    resolution_m=RESOLUTION_M,
)  # fmt: skip
N_UGV, N_MAV, N_GROUPS = 40, 20, 6
ROOM_M, DOOR_M = 20.0, 2.0
LASER_M = 8.0

Grid = npt.NDArray[np.int8]
BoolGrid = npt.NDArray[np.bool_]


def _office(rng: np.random.Generator) -> tuple[BoolGrid, BoolGrid]:
    """(walls, desks): rooms of ``ROOM_M`` with a door in every wall, desks in the rooms."""
    h, w = GEOMETRY.height, GEOMETRY.width
    room, door = round(ROOM_M / RESOLUTION_M), round(DOOR_M / RESOLUTION_M)
    walls = np.zeros((h, w), dtype=bool)
    walls[[0, -1], :] = True
    walls[:, [0, -1]] = True
    for iy in range(room, h - 1, room):
        walls[iy, :] = True
        for x0 in range(0, w - 1, room):  # one door per room side
            gap = x0 + int(rng.integers(door, room - 2 * door))
            walls[iy, gap : gap + door] = False
    for ix in range(room, w - 1, room):
        walls[:, ix] = True
        for y0 in range(0, h - 1, room):
            gap = y0 + int(rng.integers(door, room - 2 * door))
            walls[gap : gap + door, ix] = False
    desks = np.zeros((h, w), dtype=bool)
    dw, dh = round(1.2 / RESOLUTION_M), round(0.6 / RESOLUTION_M)
    for y0 in range(0, h - room + 1, room):
        for x0 in range(0, w - room + 1, room):
            for _ in range(3):
                x = x0 + int(rng.integers(8, room - 8 - dw))
                y = y0 + int(rng.integers(8, room - 8 - dh))
                desks[y : y + dh, x : x + dw] = True
    return walls, desks


def _free_cell(
    rng: np.random.Generator, blocked: BoolGrid, centre_m: tuple[float, float], sigma_m: float
) -> tuple[float, float]:
    """A position drawn around ``centre_m`` whose cell and 3x3 neighbours are free."""
    while True:
        x, y = rng.normal(centre_m, sigma_m)
        ix, iy = GEOMETRY.world_to_cell(float(x), float(y))
        inside = 2 <= ix < GEOMETRY.width - 2 and 2 <= iy < GEOMETRY.height - 2
        if inside and not blocked[iy - 2 : iy + 3, ix - 2 : ix + 3].any():
            return GEOMETRY.cell_to_world(ix, iy)


def _scan(
    blocked: BoolGrid, desks: BoolGrid, xy: tuple[float, float], floor: Grid, elevated: Grid
) -> None:
    """Mark what a laser at ``xy`` sees into an agent's ``floor`` and ``elevated`` layers."""
    angles = np.deg2rad(np.arange(360.0))
    steps = np.arange(0.0, LASER_M, RESOLUTION_M / 2)
    xs = xy[0] + np.cos(angles)[:, None] * steps[None, :]
    ys = xy[1] + np.sin(angles)[:, None] * steps[None, :]
    ix = np.clip(((xs - GEOMETRY.origin_x_m) / RESOLUTION_M).astype(int), 0, GEOMETRY.width - 1)
    iy = np.clip(((ys - GEOMETRY.origin_y_m) / RESOLUTION_M).astype(int), 0, GEOMETRY.height - 1)
    hit = blocked[iy, ix]
    # A ray sees up to and including its first blocked cell.
    first = np.where(hit.any(axis=1), hit.argmax(axis=1), steps.size - 1)
    seen = np.arange(steps.size)[None, :] <= first[:, None]
    sx, sy = ix[seen], iy[seen]
    wall = blocked[sy, sx]
    floor[sy[~wall], sx[~wall]] = np.maximum(floor[sy[~wall], sx[~wall]], FREE)
    floor[sy[wall], sx[wall]] = OCCUPIED
    desk = desks[sy, sx]
    elevated[sy[~desk], sx[~desk]] = np.maximum(elevated[sy[~desk], sx[~desk]], FREE)
    elevated[sy[desk], sx[desk]] = DETECTED


class Maps:
    """Each agent's own layers; ``joined`` is the coordinator's per-sender join (the max)."""

    def __init__(self, own: dict[str, tuple[Grid, Grid]]) -> None:
        self.own = own

    def joined(self, members: Sequence[str]) -> tuple[Grid, Grid]:
        shape = (GEOMETRY.height, GEOMETRY.width)
        floor = np.full(shape, UNKNOWN, dtype=np.int8)
        elevated = np.full(shape, UNKNOWN, dtype=np.int8)
        for m in members:
            np.maximum(floor, self.own[m][0], out=floor)
            np.maximum(elevated, self.own[m][1], out=elevated)
        return floor, elevated


def instance(
    seed: int,
) -> tuple[list[RobotState], dict[str, MavStatus], Maps]:
    """Robots, MAV states and every agent's own map of one seeded instance."""
    rng = np.random.default_rng(seed)
    walls, desks = _office(rng)
    blocked = walls | desks
    margin = 10.0
    groups = [
        (
            float(rng.uniform(margin, WIDTH_M - margin)),
            float(rng.uniform(margin, HEIGHT_M - margin)),
        )
        for _ in range(N_GROUPS)
    ]
    robots: list[RobotState] = []
    own: dict[str, tuple[Grid, Grid]] = {}
    shape = (GEOMETRY.height, GEOMETRY.width)
    for i in range(N_UGV):
        xy = _free_cell(rng, blocked, groups[i % N_GROUPS], 4.0)
        floor = np.full(shape, UNKNOWN, dtype=np.int8)
        elevated = np.full(shape, UNKNOWN, dtype=np.int8)
        for place in (xy, _free_cell(rng, blocked, xy, 2.0), _free_cell(rng, blocked, xy, 2.0)):
            _scan(blocked, desks, place, floor, elevated)
        agent = f"ugv{i + 1}"
        robots.append(RobotState(agent_id=agent, kind="ugv", x_m=xy[0], y_m=xy[1]))
        own[agent] = (floor, elevated)
    mavs: dict[str, MavStatus] = {}
    for i in range(N_MAV):
        ugv = robots[i]
        floor = np.full(shape, UNKNOWN, dtype=np.int8)
        elevated = np.full(shape, UNKNOWN, dtype=np.int8)
        _scan(blocked, desks, (ugv.x_m, ugv.y_m), floor, elevated)
        agent = f"mav{i + 1}"
        robots.append(RobotState(agent_id=agent, kind="mav", x_m=ugv.x_m, y_m=ugv.y_m))
        own[agent] = (floor, elevated)
        mavs[agent] = MavStatus(state="passive", follows=ugv.agent_id)
    return robots, mavs, Maps(own)
