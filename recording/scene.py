"""Foxglove well-known messages built from tandem's data (pure: no bus, no files).

Everything is drawn in the map frame (``frame_id`` of the grid geometry, ``map`` by
default), z up; ``Grid`` cells follow the ROS convention of protocol/grid.py, so cell
(0, 0) touches the origin and rows run along +y, as foxglove.Grid expects.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

import numpy as np
import numpy.typing as npt
from foxglove.messages import (
    Color,
    CubePrimitive,
    Grid,
    LinePrimitive,
    LinePrimitiveLineType,
    PackedElementField,
    PackedElementFieldNumericType,
    Point3,
    Pose,
    PoseInFrame,
    Quaternion,
    SceneEntity,
    SceneEntityDeletion,
    SceneEntityDeletionType,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    Vector2,
    Vector3,
)

from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from recording.colors import agent_color

__all__ = [
    "GRID_FIELDS",
    "SHADE",
    "agent_entity",
    "assignment_entity",
    "color_of",
    "delete_entities",
    "frontier_cells",
    "frontier_entity",
    "grid_message",
    "path_entity",
    "pose_in_frame",
    "route_entity",
    "stamp",
    "yaw_quaternion",
]

#: Grey level of each cell value in the grid's ``shade`` field: the usual map look (free
#: white, unknown grey, occupied black) with a white-to-black gradient over 0-255.
SHADE: Final[dict[int, int]] = {FREE: 0, UNKNOWN: 128, OCCUPIED: 255}
#: ``occupancy`` is the ROS value (-1, 0, 100); ``shade`` is what the layout colours by.
GRID_FIELDS: Final = (
    PackedElementField(name="occupancy", offset=0, type=PackedElementFieldNumericType.Int8),
    PackedElementField(name="shade", offset=1, type=PackedElementFieldNumericType.Uint8),
)
#: Each cell byte (an int8 value seen as uint8) to its two packed bytes, value then shade,
#: as one little-endian uint16: a grid packs in one table lookup.
_PACKED_LUT: Final = np.arange(256, dtype="<u2")
for _value, _shade in SHADE.items():
    _PACKED_LUT[_value & 0xFF] |= _shade << 8
#: Marker size of a vehicle (metres) and height of its label above it.
AGENT_SIZE_M: Final = 0.35
LABEL_Z_M: Final = 0.6


def stamp(t_ns: int) -> Timestamp:
    """A foxglove Timestamp of nanoseconds since the epoch."""
    return Timestamp(sec=t_ns // 1_000_000_000, nsec=t_ns % 1_000_000_000)


def yaw_quaternion(yaw_rad: float) -> Quaternion:
    """Rotation by ``yaw_rad`` about z."""
    return Quaternion(x=0.0, y=0.0, z=float(np.sin(yaw_rad / 2)), w=float(np.cos(yaw_rad / 2)))


def color_of(agent_id: str, alpha: float = 1.0) -> Color:
    """The vehicle's colour (recording.colors) as a foxglove Color."""
    r, g, b = agent_color(agent_id)
    return Color(r=r, g=g, b=b, a=alpha)


def _pose(x_m: float, y_m: float, z_m: float = 0.0, yaw_rad: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x_m, y=y_m, z=z_m), orientation=yaw_quaternion(yaw_rad))


def grid_message(cells: npt.NDArray[np.int8], geometry: GridGeometry, t_ns: int) -> Grid:
    """An occupancy grid (height, width) of ROS values as a foxglove Grid (2 bytes a cell)."""
    flat = np.ascontiguousarray(cells, dtype=np.int8).reshape(-1)
    packed = _PACKED_LUT[flat.view(np.uint8)]
    res = geometry.resolution_m
    return Grid(
        timestamp=stamp(t_ns),
        frame_id=geometry.frame,
        pose=_pose(geometry.origin_x_m, geometry.origin_y_m),
        column_count=geometry.width,
        cell_size=Vector2(x=res, y=res),
        row_stride=2 * geometry.width,
        cell_stride=2,
        fields=list(GRID_FIELDS),
        data=packed.tobytes(),
    )


def frontier_cells(cells: npt.NDArray[np.int8]) -> npt.NDArray[np.int64]:
    """(iy, ix) of free cells with an unknown 4-neighbour: the frontier as the map shows it.

    This is the visual frontier of the merged map (Yamauchi's definition); the coordinator's
    own frontiers are clustered and filtered (coordinator/frontiers.py) and not on the bus.
    """
    free = cells == FREE
    unknown = cells == UNKNOWN
    near = np.zeros_like(free)
    near[1:, :] |= unknown[:-1, :]
    near[:-1, :] |= unknown[1:, :]
    near[:, 1:] |= unknown[:, :-1]
    near[:, :-1] |= unknown[:, 1:]
    return np.argwhere(free & near)


def frontier_entity(
    cells_iy_ix: npt.NDArray[np.int64], geometry: GridGeometry, t_ns: int
) -> SceneEntity:
    """Frontier cells as one entity: a cell-long, cell-thick segment per cell."""
    res = geometry.resolution_m
    x = geometry.origin_x_m + (cells_iy_ix[:, 1] + 0.5) * res
    y = geometry.origin_y_m + (cells_iy_ix[:, 0] + 0.5) * res
    half = res / 2
    points = [
        Point3(x=xi + dx, y=yi, z=0.02)
        for xi, yi in zip(x.tolist(), y.tolist(), strict=True)
        for dx in (-half, half)
    ]
    line = LinePrimitive(
        type=LinePrimitiveLineType.LineList,
        thickness=res,
        points=points,
        color=Color(r=0.0, g=0.75, b=1.0, a=0.9),
    )
    return SceneEntity(timestamp=stamp(t_ns), frame_id=geometry.frame, id="frontiers", lines=[line])


def agent_entity(
    agent_id: str, *, x_m: float, y_m: float, z_m: float, yaw_rad: float, frame: str, t_ns: int
) -> SceneEntity:
    """A vehicle: a cube in its colour, turned to its heading, with its id above it."""
    size = Vector3(x=AGENT_SIZE_M, y=AGENT_SIZE_M * 0.7, z=AGENT_SIZE_M * 0.5)
    return SceneEntity(
        timestamp=stamp(t_ns),
        frame_id=frame,
        id=f"agent/{agent_id}",
        cubes=[
            CubePrimitive(pose=_pose(x_m, y_m, z_m, yaw_rad), size=size, color=color_of(agent_id))
        ],
        texts=[
            TextPrimitive(
                pose=_pose(x_m, y_m, z_m + LABEL_Z_M),
                billboard=True,
                font_size=14.0,
                scale_invariant=True,
                color=Color(r=0.0, g=0.0, b=0.0, a=1.0),
                text=agent_id,
            )
        ],
    )


def pose_in_frame(
    *, x_m: float, y_m: float, z_m: float, yaw_rad: float, frame: str, t_ns: int
) -> PoseInFrame:
    """A pose as a foxglove PoseInFrame."""
    return PoseInFrame(timestamp=stamp(t_ns), frame_id=frame, pose=_pose(x_m, y_m, z_m, yaw_rad))


def _polyline(xy: npt.NDArray[np.floating], z_m: float) -> list[Point3]:
    return [Point3(x=x, y=y, z=z_m) for x, y in np.asarray(xy, dtype=float).tolist()]


def path_entity(
    entity_id: str,
    agent_id: str,
    xy: npt.NDArray[np.floating],
    frame: str,
    t_ns: int,
    *,
    thickness_m: float = 0.05,
    alpha: float = 1.0,
    z_m: float = 0.05,
) -> SceneEntity:
    """A polyline (n, 2) in the vehicle's colour."""
    line = LinePrimitive(
        type=LinePrimitiveLineType.LineStrip,
        thickness=thickness_m,
        points=_polyline(xy, z_m),
        color=color_of(agent_id, alpha),
    )
    return SceneEntity(timestamp=stamp(t_ns), frame_id=frame, id=entity_id, lines=[line])


def assignment_entity(
    agent_id: str,
    from_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    frame: str,
    t_ns: int,
) -> SceneEntity:
    """The agent-to-goal line of an assignment and a sphere on the goal."""
    line = LinePrimitive(
        type=LinePrimitiveLineType.LineStrip,
        thickness=0.03,
        points=[
            Point3(x=from_xy[0], y=from_xy[1], z=0.1),
            Point3(x=goal_xy[0], y=goal_xy[1], z=0.1),
        ],
        color=color_of(agent_id, 0.6),
    )
    goal = SpherePrimitive(
        pose=_pose(goal_xy[0], goal_xy[1], 0.1),
        size=Vector3(x=0.2, y=0.2, z=0.2),
        color=color_of(agent_id),
    )
    return SceneEntity(
        timestamp=stamp(t_ns), frame_id=frame, id=f"assign/{agent_id}", lines=[line], spheres=[goal]
    )


def route_entity(
    agent_id: str,
    path_xy: npt.NDArray[np.floating],
    stops_xy: Sequence[tuple[float, float]],
    frame: str,
    t_ns: int,
) -> SceneEntity:
    """A watchman tour: its polyline and a sphere at every viewpoint it stops at."""
    line = LinePrimitive(
        type=LinePrimitiveLineType.LineStrip,
        thickness=0.05,
        points=_polyline(path_xy, 0.05),
        color=color_of(agent_id, 0.8),
    )
    spheres = [
        SpherePrimitive(
            pose=_pose(x, y, 0.1), size=Vector3(x=0.25, y=0.25, z=0.25), color=color_of(agent_id)
        )
        for x, y in stops_xy
    ]
    return SceneEntity(
        timestamp=stamp(t_ns), frame_id=frame, id=f"route/{agent_id}", lines=[line], spheres=spheres
    )


def delete_entities(ids: Sequence[str], t_ns: int) -> SceneUpdate:
    """A SceneUpdate that removes the entities ``ids``."""
    return SceneUpdate(
        deletions=[
            SceneEntityDeletion(
                timestamp=stamp(t_ns), type=SceneEntityDeletionType.MatchingId, id=entity_id
            )
            for entity_id in ids
        ]
    )
