"""Target estimation for dynamic tracking: one Kalman filter per target.

Each step a MAV team predicts where every target will be (the predictions decide which
primitive senses which target, thesis ch. 3.1), moves, and corrects the filters of the
targets it sees. Model (that of Sung et al.'s journal version): x' = A x + B u + w, z = H x + v,
A = I, B = dt I, H = I, w ~ N(0, Q), v ~ N(0, R), Q = q I, R = r I; the control input u is the
drift velocity the target motion model expects.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from coordinator.tracking.errors import TrackingError

__all__ = ["KalmanBank"]

Array = npt.NDArray[np.float64]


class KalmanBank:
    """One Kalman filter per target: x' = A x + B u + w, z = x + v (A = I, B = dt I)."""

    def __init__(self, mean: Array, *, dt_s: float, q: float, r: float, p0: float) -> None:
        if mean.ndim != 2 or mean.shape[1] != 2:
            raise TrackingError(f"mean must be (n, 2), got {mean.shape}")
        if not all(math.isfinite(v) and v > 0 for v in (dt_s, q, r, p0)):
            raise TrackingError("dt_s, q, r and p0 must be finite and > 0")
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
