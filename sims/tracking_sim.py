"""The simulated dynamic tracking scenario: MAVs over water follow drifting targets.

Each step (thesis ch. 3.1): the team's Kalman filters predict every target
(``coordinator.tracking.estimation``), the SATA problem is built from the predictions
(``coordinator.tracking.dynamic``) and solved by the chosen solver, the MAVs move, the
simulated targets move (``sims.tracking_motion``), and every target truly inside some FoV
is measured (z = true position + N(0, R)) and counted as tracked.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from coordinator.tracking.dynamic import (
    CircularFov,
    FieldOfView,
    PrimitiveSet,
    SquareFov,
    build_problem,
    chosen_ends,
)
from coordinator.tracking.estimation import KalmanBank
from coordinator.tracking.solver import TrackingSolver
from sims.errors import TrackingRunError
from sims.tracking_motion import ExpandingPlume, LinearDrift, TargetMotion

__all__ = ["StepRecord", "StepView", "TrackScenario", "run_scenario"]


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
    """What happened in one step (``bytes_*``: the solve's bus traffic, 0 if it had none)."""

    step: int
    tracked: int
    predicted_covered: int
    solve_time_s: float
    rounds: int
    bytes_sent: int = 0
    bytes_received: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class StepView:
    """Where everything is after one step (what a recording or a live view shows)."""

    step: int
    robot_xy: npt.NDArray[np.float64]
    target_xy: npt.NDArray[np.float64]
    seen: npt.NDArray[np.bool_]


def run_scenario(
    scenario: TrackScenario,
    solver: TrackingSolver,
    rng: np.random.Generator,
    *,
    stop: threading.Event | None = None,
    on_step: Callable[[StepView], None] | None = None,
) -> list[StepRecord]:
    """Run every step; ``tracked`` counts targets truly inside some MAV's FoV after moving.

    Setting ``stop`` ends the run before its next step (the records so far are returned).
    ``on_step`` is told the MAVs' and targets' positions after each step.
    """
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
        if stop is not None and stop.is_set():
            break
        predicted = kf.predict(motion.nominal_velocity(kf.mean))
        problem, ends = build_problem(robot_xy, predicted, prims, fov)
        sol = solver.solve(problem)
        robot_xy = chosen_ends(ends, sol.chosen)
        motion.advance(scenario.dt_s, rng)
        truth = motion.positions()
        seen = np.zeros(scenario.targets, dtype=bool)
        for i in range(scenario.robots):
            seen |= fov.contains(robot_xy[i], truth)
        index = np.flatnonzero(seen)
        if on_step is not None:
            on_step(
                StepView(step=step, robot_xy=robot_xy.copy(), target_xy=truth.copy(), seen=seen)
            )
        kf.update(index, truth[index] + rng.normal(0.0, r_std, size=(index.size, 2)))
        out.append(
            StepRecord(
                step=step,
                tracked=int(index.size),
                predicted_covered=sol.covered,
                solve_time_s=sol.solve_time_s,
                rounds=sol.rounds,
                bytes_sent=sol.bytes_sent,
                bytes_received=sol.bytes_received,
            )
        )
    return out
