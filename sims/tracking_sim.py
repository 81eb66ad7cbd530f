"""Dynamic multi-target tracking: MAVs over water choose motion primitives every step.

Thesis ch. 3.1: a motion primitive is the position a MAV reaches in one step; it tracks a
target if the target's *predicted* position is in its field of view (FoV) at the end of the
primitive. Each step: a Kalman filter per target predicts (A = I, B = dt I, Q = q I,
R = r I, the model of Sung et al.'s journal version; the control input is the drift the
motion model expects), the SATA problem is built from the predictions and solved by the
chosen algorithm, the MAVs move, the targets move, and every target truly inside some FoV
is measured (z = true position + N(0, R)) and counted as tracked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt

from coordinator.tracking.model import Primitive, Robot, TrackingProblem
from coordinator.tracking.solver import TrackingSolver
from sims.errors import TrackingRunError
from sims.tracking_motion import ExpandingPlume, LinearDrift, TargetMotion

__all__ = [
    "CircularFov",
    "FieldOfView",
    "KalmanBank",
    "PrimitiveSet",
    "SquareFov",
    "StepRecord",
    "TrackScenario",
    "build_problem",
    "run_scenario",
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
            raise TrackingRunError(f"half_side_m must be > 0, got {self.half_side_m}")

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
            raise TrackingRunError(f"radius_m must be > 0, got {self.radius_m}")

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
            raise TrackingRunError(f"step_m must be > 0, got {self.step_m}")
        if self.headings < 1:
            raise TrackingRunError(f"headings must be >= 1, got {self.headings}")

    def offsets(self) -> Array:
        """(headings + 1, 2) displacements; row 0 is hover."""
        ang = 2.0 * np.pi * np.arange(self.headings) / self.headings
        moves = self.step_m * np.column_stack([np.cos(ang), np.sin(ang)])
        return np.vstack([np.zeros((1, 2)), moves])


class KalmanBank:
    """One Kalman filter per target: x' = A x + B u + w, z = x + v (A = I, B = dt I)."""

    def __init__(self, mean: Array, *, dt_s: float, q: float, r: float, p0: float) -> None:
        if mean.ndim != 2 or mean.shape[1] != 2:
            raise TrackingRunError(f"mean must be (n, 2), got {mean.shape}")
        if not all(math.isfinite(v) and v > 0 for v in (dt_s, q, r, p0)):
            raise TrackingRunError("dt_s, q, r and p0 must be finite and > 0")
        n = mean.shape[0]
        self.A = np.eye(2)
        self.B = dt_s * np.eye(2)
        self.Q = q * np.eye(2)
        self.R = r * np.eye(2)
        self.mean = mean.astype(np.float64, copy=True)
        self.cov = np.repeat((p0 * np.eye(2))[None], n, axis=0)

    def predict(self, u: Array) -> Array:
        """Advance every filter with control ``u`` (n, 2); return the predicted means."""
        self.mean = self.mean @ self.A.T + u @ self.B.T
        self.cov = self.A @ self.cov @ self.A.T + self.Q
        return self.mean.copy()

    def update(self, index: npt.NDArray[np.intp], z: Array) -> None:
        """Correct the filters ``index`` with measurements ``z`` (len(index), 2)."""
        if index.size == 0:
            return
        P = self.cov[index]
        S = P + self.R  # H = I
        K = P @ np.linalg.inv(S)
        innovation = z - self.mean[index]
        self.mean[index] += np.einsum("nij,nj->ni", K, innovation)
        self.cov[index] = (np.eye(2) - K) @ P


def build_problem(
    robot_xy: Array, predicted: Array, prims: PrimitiveSet, fov: FieldOfView
) -> tuple[TrackingProblem, Array]:
    """The SATA instance of one step and the (robots, primitives, 2) primitive positions.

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


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackScenario:
    """A dynamic tracking run (lengths in metres, times in seconds)."""

    robots: int = 10
    targets: int = 30
    steps: int = 40
    area_m: float = 100.0
    fov: Literal["square", "circle"] = "square"
    fov_size_m: float = 10.0
    step_m: float = 5.0
    headings: int = 4
    motion: Literal["drift", "plume"] = "drift"
    speed_mps: float = 1.0
    noise_m: float = 0.3
    dt_s: float = 1.0
    q: float = 0.1
    r: float = 0.05

    def __post_init__(self) -> None:
        if self.robots < 1 or self.targets < 1 or self.steps < 1:
            raise TrackingRunError("robots, targets and steps must be >= 1")
        for name in ("area_m", "fov_size_m", "step_m", "dt_s", "q", "r"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise TrackingRunError(f"{name} must be finite and > 0, got {v}")
        for name in ("speed_mps", "noise_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise TrackingRunError(f"{name} must be finite and >= 0, got {v}")
        if self.fov not in ("square", "circle"):
            raise TrackingRunError(f"fov must be 'square' or 'circle', got {self.fov!r}")
        if self.motion not in ("drift", "plume"):
            raise TrackingRunError(f"motion must be 'drift' or 'plume', got {self.motion!r}")
        if self.headings < 1:
            raise TrackingRunError(f"headings must be >= 1, got {self.headings}")

    def field_of_view(self) -> FieldOfView:
        """The FoV shape this scenario names."""
        if self.fov == "square":
            return SquareFov(half_side_m=self.fov_size_m)
        return CircularFov(radius_m=self.fov_size_m)

    def target_motion(self, rng: np.random.Generator) -> TargetMotion:
        """The target motion model this scenario names, with seeded initial state."""
        if self.motion == "drift":
            return LinearDrift.random(rng, self.targets, self.area_m, self.speed_mps, self.noise_m)
        return ExpandingPlume.random(rng, self.targets, self.area_m, self.speed_mps, self.noise_m)


@dataclass(frozen=True, slots=True, kw_only=True)
class StepRecord:
    """What happened in one step."""

    step: int
    tracked: int
    predicted_covered: int
    solve_time_s: float
    rounds: int


def run_scenario(
    scenario: TrackScenario, solver: TrackingSolver, rng: np.random.Generator
) -> list[StepRecord]:
    """Run every step; ``tracked`` counts targets truly inside some MAV's FoV after moving."""
    motion = scenario.target_motion(rng)
    fov = scenario.field_of_view()
    prims = PrimitiveSet(step_m=scenario.step_m, headings=scenario.headings)
    robot_xy = rng.uniform(0.0, scenario.area_m, size=(scenario.robots, 2))
    r_std = math.sqrt(scenario.r)
    kf = KalmanBank(
        motion.positions() + rng.normal(0.0, r_std, size=(scenario.targets, 2)),
        dt_s=scenario.dt_s,
        q=scenario.q,
        r=scenario.r,
        p0=scenario.r,
    )
    out: list[StepRecord] = []
    for step in range(scenario.steps):
        predicted = kf.predict(motion.nominal_velocity(kf.mean))
        problem, ends = build_problem(robot_xy, predicted, prims, fov)
        sol = solver.solve(problem)
        k = prims.headings + 1
        robot_xy = np.array([ends[i, sol.chosen[i] - i * k] for i in range(scenario.robots)])
        motion.advance(scenario.dt_s, rng)
        truth = motion.positions()
        seen = np.zeros(scenario.targets, dtype=bool)
        for i in range(scenario.robots):
            seen |= fov.contains(robot_xy[i], truth)
        index = np.flatnonzero(seen)
        kf.update(index, truth[index] + rng.normal(0.0, r_std, size=(index.size, 2)))
        out.append(
            StepRecord(
                step=step,
                tracked=int(index.size),
                predicted_covered=sol.covered,
                solve_time_s=sol.solve_time_s,
                rounds=sol.rounds,
            )
        )
    return out
