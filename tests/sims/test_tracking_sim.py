"""Dynamic tracking scenario: Kalman filter, footprints, primitives, motion and the loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coordinator.tracking.registry import SOLVERS
from coordinator.tracking.solver import SolverOptions
from sims.errors import TrackingRunError
from sims.tracking_motion import ExpandingPlume, LinearDrift
from sims.tracking_sim import (
    CircularFov,
    KalmanBank,
    PrimitiveSet,
    SquareFov,
    TrackScenario,
    build_problem,
    run_scenario,
)


def test_kalman_matches_scalar_recursion() -> None:
    """With A = I, B = dt I and isotropic Q, R the covariance follows p+q, then pr/(p+r)."""
    kf = KalmanBank(np.zeros((1, 2)), dt_s=0.5, q=0.1, r=0.05, p0=1.0)
    p, x = 1.0, 0.0
    for k in range(20):
        kf.predict(np.array([[2.0, -2.0]]))
        p, x = p + 0.1, x + 0.5 * 2.0
        z = x + 0.3 * math.sin(k)
        kf.update(np.array([0]), np.array([[z, -z]]))
        gain = p / (p + 0.05)
        x, p = x + gain * (z - x), (1 - gain) * p
        assert kf.cov[0, 0, 0] == pytest.approx(p, rel=1e-12)
        assert kf.cov[0, 0, 1] == pytest.approx(0.0, abs=1e-15)
        assert kf.mean[0, 0] == pytest.approx(x, rel=1e-12)
        assert kf.mean[0, 1] == pytest.approx(-x, rel=1e-12)
    fixed = (-0.1 + math.sqrt(0.01 + 4 * 0.1 * 0.05)) / 2  # p = (p+q) r / (p+q+r)
    assert p == pytest.approx(fixed, rel=1e-6)


def test_unmeasured_filter_grows_by_q_per_step() -> None:
    """Without measurements the covariance grows by Q every prediction."""
    kf = KalmanBank(np.zeros((3, 2)), dt_s=1.0, q=0.1, r=0.05, p0=0.05)
    for _ in range(10):
        kf.predict(np.zeros((3, 2)))
    kf.update(np.array([], dtype=np.intp), np.zeros((0, 2)))
    assert np.allclose(kf.cov, (0.05 + 1.0) * np.eye(2))


def test_square_and_circle_differ_at_the_corner() -> None:
    """The square's corner is inside the square and outside the inscribed circle."""
    pts = np.array([[2.0, 2.0], [2.0, 0.0], [2.1, 0.0]])
    assert SquareFov(half_side_m=2.0).contains(np.zeros(2), pts).tolist() == [True, True, False]
    assert CircularFov(radius_m=2.0).contains(np.zeros(2), pts).tolist() == [False, True, False]


def test_primitives_are_hover_then_headings() -> None:
    """Row 0 is hover; the others have length step_m at evenly spaced headings."""
    off = PrimitiveSet(step_m=3.0, headings=4).offsets()
    assert off.shape == (5, 2)
    assert np.allclose(off[0], 0.0)
    assert np.allclose(np.linalg.norm(off[1:], axis=1), 3.0)
    assert np.allclose(off[1:], [[3, 0], [0, 3], [-3, 0], [0, -3]], atol=1e-12)


def test_build_problem_sensing_matches_brute_force() -> None:
    """A primitive senses exactly the predicted targets within its footprint."""
    rng = np.random.default_rng(3)
    robots, targets = rng.uniform(0, 30, (4, 2)), rng.uniform(0, 30, (25, 2))
    prims = PrimitiveSet(step_m=4.0, headings=8)
    problem, ends = build_problem(robots, targets, prims, CircularFov(radius_m=6.0))
    for r in problem.robots:
        for m, p in enumerate(r.primitives):
            end = robots[r.robot_id] + prims.offsets()[m]
            assert np.allclose(ends[r.robot_id, m], end)
            want = [j for j in range(25) if math.dist(end, targets[j]) <= 6.0]
            assert sorted(p.targets) == want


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
