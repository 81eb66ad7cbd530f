"""The simulated dynamic tracking scenario: target motion and the step loop."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from coordinator.tracking.model import TrackingProblem
from coordinator.tracking.registry import SOLVERS
from coordinator.tracking.solver import SolverOptions, TrackingSolution
from sims.errors import TrackingRunError
from sims.tracking_motion import ExpandingPlume, LinearDrift
from sims.tracking_sim import TrackScenario, run_scenario


def test_drift_without_noise_is_linear() -> None:
    """A noise-free drifting target moves by v dt per step."""
    m = LinearDrift(np.array([[1.0, 2.0]]), np.array([[0.5, -1.0]]), 0.0)
    for _ in range(4):
        m.advance(2.0, np.random.default_rng(0))
    assert np.allclose(m.positions(), [[5.0, -6.0]])


def test_plume_expands_around_its_drifting_centre() -> None:
    """Noise-free plume points keep their bearing and gain expansion*t of radius."""
    xy = np.array([[11.0, 10.0], [10.0, 7.0]])
    plume = ExpandingPlume(xy, (10.0, 10.0), (1.0, 0.0), 0.5, 0.0)
    for _ in range(6):
        plume.advance(1.0, np.random.default_rng(0))
    centre = np.array([16.0, 10.0])
    assert np.allclose(plume.centre, centre)
    assert np.allclose(np.linalg.norm(plume.positions() - centre, axis=1), [4.0, 6.0])


def test_scenario_is_deterministic_for_a_seed() -> None:
    """The same seed and solver give the same per-step records."""
    sc = TrackScenario(robots=4, targets=10, steps=5, motion="plume")

    def tracked(seed: int) -> list[tuple[int, int]]:
        recs = run_scenario(sc, SOLVERS["greedy"](SolverOptions()), np.random.default_rng(seed))
        return [(r.tracked, r.predicted_covered) for r in recs]

    assert tracked(5) == tracked(5)


def test_optimal_first_step_covers_at_least_the_others() -> None:
    """On the identical first step the optimum predicts at least local's and greedy's cover."""
    sc = TrackScenario(robots=5, targets=15, steps=1, area_m=50.0)
    first = {
        name: run_scenario(sc, SOLVERS[name](SolverOptions()), rng=np.random.default_rng(2))[
            0
        ].predicted_covered
        for name in ("optimal", "local", "greedy", "random")
    }
    assert first["optimal"] >= max(first["local"], first["greedy"], first["random"])
    assert all(0 <= v <= 15 for v in first.values())


def test_scenario_rejects_bad_values() -> None:
    """Non-positive sizes and unknown shapes are refused with the field named."""
    with pytest.raises(TrackingRunError, match="fov_size_m"):
        TrackScenario(fov_size_m=0.0)
    with pytest.raises(TrackingRunError, match="motion"):
        TrackScenario(motion="tide")  # type: ignore[arg-type]  # deliberately wrong


def test_stop_ends_the_run_after_the_current_step() -> None:
    """A stop set during step 2 leaves exactly the records of steps 0 and 1."""
    sc = TrackScenario(robots=3, targets=6, steps=5)
    stop = threading.Event()
    greedy = SOLVERS["greedy"](SolverOptions())

    class StopAfterTwo:
        calls = 0

        def solve(self, problem: TrackingProblem) -> TrackingSolution:
            self.calls += 1
            if self.calls == 2:
                stop.set()
            return greedy.solve(problem)

    recs = run_scenario(sc, StopAfterTwo(), np.random.default_rng(0), stop=stop)
    assert [r.step for r in recs] == [0, 1]
