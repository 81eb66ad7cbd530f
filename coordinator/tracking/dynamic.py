"""One step of dynamic tracking as a SATA problem: footprints, motion primitives, sensing.

Thesis ch. 3.1: a motion primitive is the position a MAV reaches in one step; it tracks a
target if the target's *predicted* position is in the MAV's field of view (FoV) at the end
of the primitive. ``build_problem`` turns robot positions and predicted target positions
into the ``TrackingProblem`` of Eq. 3.1-3.2 (sensing weights c = 1: targets tracked).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from coordinator.tracking.errors import TrackingError
from coordinator.tracking.model import Primitive, Robot, TrackingProblem

__all__ = [
    "CircularFov",
    "FieldOfView",
    "PrimitiveSet",
    "SquareFov",
    "build_problem",
    "chosen_ends",
]

Array = npt.NDArray[np.float64]


class FieldOfView(Protocol):
    """A down-facing camera footprint on the water plane."""

    def contains(self, centre: Array, points: Array) -> npt.NDArray[np.bool_]:
        """Which of ``points`` (n, 2) lie in the footprint centred at ``centre`` (2,)."""
        ...


@dataclass(frozen=True, slots=True, kw_only=True)
class SquareFov:
    """Axis-aligned square footprint of half side ``half_side_m``."""

    half_side_m: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.half_side_m) and self.half_side_m > 0):
            raise TrackingError(f"half_side_m must be > 0, got {self.half_side_m}")

    def contains(self, centre: Array, points: Array) -> npt.NDArray[np.bool_]:
        """Chebyshev distance <= half side."""
        out: npt.NDArray[np.bool_] = np.all(np.abs(points - centre) <= self.half_side_m, axis=1)
        return out


@dataclass(frozen=True, slots=True, kw_only=True)
class CircularFov:
    """Disc footprint of radius ``radius_m``."""

    radius_m: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius_m) and self.radius_m > 0):
            raise TrackingError(f"radius_m must be > 0, got {self.radius_m}")

    def contains(self, centre: Array, points: Array) -> npt.NDArray[np.bool_]:
        """Euclidean distance <= radius."""
        d2 = np.sum((points - centre) ** 2, axis=1)
        out: npt.NDArray[np.bool_] = d2 <= self.radius_m**2
        return out


@dataclass(frozen=True, slots=True, kw_only=True)
class PrimitiveSet:
    """Hover plus ``headings`` moves of ``step_m`` at angles 2 pi k / headings."""

    step_m: float
    headings: int = 4

    def __post_init__(self) -> None:
        if not (math.isfinite(self.step_m) and self.step_m > 0):
            raise TrackingError(f"step_m must be > 0, got {self.step_m}")
        if self.headings < 1:
            raise TrackingError(f"headings must be >= 1, got {self.headings}")

    def offsets(self) -> Array:
        """(headings + 1, 2) displacements; row 0 is hover."""
        ang = 2.0 * np.pi * np.arange(self.headings) / self.headings
        moves = self.step_m * np.column_stack([np.cos(ang), np.sin(ang)])
        return np.vstack([np.zeros((1, 2)), moves])


def build_problem(
    robot_xy: Array, predicted: Array, prims: PrimitiveSet, fov: FieldOfView
) -> tuple[TrackingProblem, Array]:
    """The SATA instance of one step and the (robots, primitives, 2) primitive end points.

    Robot i is id i; its primitive k is id i * (headings + 1) + k; target j is id j and a
    primitive senses it (weight 1) when its predicted position is in the FoV at the end.
    """
    off = prims.offsets()
    ends = robot_xy[:, None, :] + off[None, :, :]
    k = off.shape[0]
    robots = []
    for i in range(robot_xy.shape[0]):
        ps = []
        for m in range(k):
            seen = np.flatnonzero(fov.contains(ends[i, m], predicted))
            ps.append(Primitive(primitive_id=i * k + m, sensing=tuple((int(t), 1.0) for t in seen)))
        robots.append(Robot(robot_id=i, primitives=tuple(ps)))
    problem = TrackingProblem(robots=tuple(robots), targets=tuple(range(predicted.shape[0])))
    return problem, ends


def chosen_ends(ends: Array, chosen: Mapping[int, int]) -> Array:
    """(robots, 2) end points of the chosen primitives, numbered as ``build_problem`` does.

    Raises:
        TrackingError: a robot is missing or chose another robot's primitive.
    """
    robots, k = ends.shape[0], ends.shape[1]
    rows = []
    for i in range(robots):
        m = chosen.get(i, -1) - i * k
        if not 0 <= m < k:
            raise TrackingError(f"robot {i} must choose one of primitives {i * k}..{i * k + k - 1}")
        rows.append(ends[i, m])
    return np.array(rows)
