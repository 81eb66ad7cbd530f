"""The per-target Kalman filters of dynamic tracking."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coordinator.tracking.errors import TrackingError
from coordinator.tracking.estimation import KalmanBank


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


def test_bad_filter_parameters_are_tracking_errors() -> None:
    """A non-positive noise or a mean that is not (n, 2) is refused with a TrackingError."""
    with pytest.raises(TrackingError, match="finite and > 0"):
        KalmanBank(np.zeros((1, 2)), dt_s=1.0, q=0.0, r=0.05, p0=1.0)
    with pytest.raises(TrackingError, match=r"\(n, 2\)"):
        KalmanBank(np.zeros(3), dt_s=1.0, q=0.1, r=0.05, p0=1.0)
