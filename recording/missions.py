"""Derived channels of the missions that are not exploration: inspection and tracking.

An inspection's tours and the viewpoints they stop at come over the bus as Routes
(:class:`~recording.view.FleetView` draws them); what the bus does not carry is the
problem itself, which :func:`log_inspection_problem` draws once: every target and every
candidate viewpoint. A tracking run's centralised solvers use no bus at all, so
:class:`TrackingView` draws each step from the simulation: the targets (tracked or not) and
every MAV with its camera footprint, in the vehicle's colour (recording.colors).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final, Literal

import foxglove
import numpy as np
import numpy.typing as npt
from foxglove.channels import PoseInFrameChannel, SceneUpdateChannel
from foxglove.messages import (
    Color,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Vector3,
)

from recording import scene, topics
from recording.errors import RecordingError

__all__ = ["FOV_SHAPES", "TrackingView", "log_inspection_problem", "mav_id", "points_entity"]

#: Camera footprint shapes (sims.tracking_sim.TrackScenario.fov).
FOV_SHAPES: Final = ("square", "circle")
#: Tracked targets are green, the others red; candidate viewpoints a light grey.
TRACKED: Final = Color(r=0.17, g=0.63, b=0.17, a=1.0)
UNTRACKED: Final = Color(r=0.84, g=0.15, b=0.16, a=1.0)
CANDIDATE: Final = Color(r=0.5, g=0.5, b=0.5, a=0.6)
_CIRCLE_SEGMENTS: Final = 32


def mav_id(index: int) -> str:
    """The id a tracking MAV is drawn under (``mav1`` for robot 0)."""
    return f"mav{index + 1}"


def points_entity(
    entity_id: str,
    xy: Sequence[tuple[float, float]] | npt.NDArray[np.floating],
    colors: Sequence[Color],
    *,
    size_m: float,
    frame: str,
    t_ns: int,
    z_m: float = 0.1,
) -> SceneEntity:
    """One sphere of ``size_m`` per point, each in its colour."""
    return SceneEntity(
        timestamp=scene.stamp(t_ns),
        frame_id=frame,
        id=entity_id,
        spheres=_spheres(xy, colors, size_m=size_m, z_m=z_m),
    )


def _spheres(
    xy: Sequence[tuple[float, float]] | npt.NDArray[np.floating],
    colors: Sequence[Color],
    *,
    size_m: float,
    z_m: float,
) -> list[SpherePrimitive]:
    return [
        SpherePrimitive(
            pose=Pose(position=Vector3(x=x, y=y, z=z_m), orientation=scene.yaw_quaternion(0.0)),
            size=Vector3(x=size_m, y=size_m, z=size_m),
            color=color,
        )
        for (x, y), color in zip(np.asarray(xy, dtype=float).tolist(), colors, strict=True)
    ]


def log_inspection_problem(
    context: foxglove.Context,
    targets_xy: Sequence[tuple[float, float]],
    viewpoints_xy: Sequence[tuple[float, float]],
    t_ns: int,
    *,
    frame: str = "map",
) -> None:
    """Draw an inspection problem's targets and candidate viewpoints (once, at ``t_ns``)."""
    targets = SceneUpdateChannel(topics.TOPIC_TARGETS, context=context)
    viewpoints = SceneUpdateChannel(topics.TOPIC_VIEWPOINTS, context=context)
    entity = points_entity(
        "targets", targets_xy, [UNTRACKED] * len(targets_xy), size_m=0.2, frame=frame, t_ns=t_ns
    )
    targets.log(SceneUpdate(entities=[entity]), log_time=t_ns)
    entity = points_entity(
        "viewpoints",
        viewpoints_xy,
        [CANDIDATE] * len(viewpoints_xy),
        size_m=0.12,
        frame=frame,
        t_ns=t_ns,
        z_m=0.05,
    )
    viewpoints.log(SceneUpdate(entities=[entity]), log_time=t_ns)


def footprint_xy(
    centre: tuple[float, float], shape: Literal["square", "circle"], size_m: float
) -> list[tuple[float, float]]:
    """The closed outline of a camera footprint (half side or radius ``size_m``)."""
    x, y = centre
    if shape == "square":
        s = size_m
        return [(x - s, y - s), (x + s, y - s), (x + s, y + s), (x - s, y + s), (x - s, y - s)]
    angles = np.linspace(0.0, 2 * math.pi, _CIRCLE_SEGMENTS + 1)
    return [(x + size_m * math.cos(a), y + size_m * math.sin(a)) for a in angles.tolist()]


class TrackingView:
    """Draws each step of a tracking run: targets, MAVs and their footprints, MAV poses.

    Args:
        context: the foxglove Context whose sinks get the channels.
        fov: the footprint shape, ``square`` or ``circle``.
        fov_size_m: its half side or radius.
        frame: the frame everything is drawn in.

    Raises:
        RecordingError: an unknown footprint shape.
    """

    def __init__(
        self,
        context: foxglove.Context,
        *,
        fov: Literal["square", "circle"],
        fov_size_m: float,
        frame: str = "map",
    ) -> None:
        if fov not in FOV_SHAPES:
            raise RecordingError(f"fov must be one of {FOV_SHAPES}, got {fov!r}")
        self.context = context
        self.fov: Literal["square", "circle"] = fov
        self.fov_size_m = fov_size_m
        self.frame = frame
        self.steps = 0
        self._targets = SceneUpdateChannel(topics.TOPIC_TARGETS, context=context)
        self._fov = SceneUpdateChannel(topics.TOPIC_FOV, context=context)
        self._poses: dict[str, PoseInFrameChannel] = {}

    def step(
        self,
        robot_xy: npt.NDArray[np.floating],
        target_xy: npt.NDArray[np.floating],
        seen: npt.NDArray[np.bool_],
        t_ns: int,
    ) -> None:
        """Draw one step: ``robot_xy`` (m, 2), ``target_xy`` (n, 2), ``seen`` (n,)."""
        colors = [TRACKED if s else UNTRACKED for s in np.asarray(seen, dtype=bool).tolist()]
        entity = points_entity(
            "targets", target_xy, colors, size_m=1.0, frame=self.frame, t_ns=t_ns
        )
        self._targets.log(SceneUpdate(entities=[entity]), log_time=t_ns)
        entities = []
        for i, (x, y) in enumerate(np.asarray(robot_xy, dtype=float).tolist()):
            agent = mav_id(i)
            outline = LinePrimitive(
                type=LinePrimitiveLineType.LineStrip,
                thickness=0.3,
                points=[
                    Point3(x=px, y=py, z=0.05)
                    for px, py in footprint_xy((x, y), self.fov, self.fov_size_m)
                ],
                color=scene.color_of(agent, 0.9),
            )
            marker = SceneEntity(
                timestamp=scene.stamp(t_ns),
                frame_id=self.frame,
                id=f"fov/{agent}",
                lines=[outline],
                spheres=_spheres([(x, y)], [scene.color_of(agent)], size_m=1.5, z_m=0.1),
            )
            entities.append(marker)
            channel = self._poses.get(agent)
            if channel is None:
                channel = PoseInFrameChannel(topics.pose_topic(agent), context=self.context)
                self._poses[agent] = channel
            pose = scene.pose_in_frame(
                x_m=x, y_m=y, z_m=0.0, yaw_rad=0.0, frame=self.frame, t_ns=t_ns
            )
            channel.log(pose, log_time=t_ns)
        self._fov.log(SceneUpdate(entities=entities), log_time=t_ns)
        self.steps += 1
