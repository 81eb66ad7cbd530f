"""The polyline a vehicle drove since its start, bounded so that a status can carry it.

A coordinator restarted mid-run knows nothing of the driving before it; the agent keeps
its start pose and the path it drove and sends them in its status (see
:class:`~protocol.messages.AgentStatus`), so the new coordinator's record of it (and the
run's map and summary) starts where the vehicle really started. The path is for drawing:
past ``max_points`` every other interior point is dropped (the start and the latest point
stay), so it stays a faithful outline of the drive at a fixed size.
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

from agents.errors import AgentConfigError
from protocol.messages import MAX_STATUS_PATH_POINTS

__all__ = ["MAX_DRIVEN_POINTS", "DrivenPath"]

#: Points an agent keeps of its driven path (a quarter of what a status may carry).
MAX_DRIVEN_POINTS: Final = MAX_STATUS_PATH_POINTS // 4


class DrivenPath:
    """The start point and the decimated polyline driven from it.

    Args:
        start_xy: where the vehicle started (map frame, metres).
        max_points: most points kept (>= 2).
    """

    def __init__(self, start_xy: tuple[float, float], max_points: int = MAX_DRIVEN_POINTS) -> None:
        if not 2 <= max_points <= MAX_STATUS_PATH_POINTS:
            raise AgentConfigError(
                f"max_points must be in 2..{MAX_STATUS_PATH_POINTS}, got {max_points}"
            )
        self.max_points = max_points
        self._points: list[tuple[float, float]] = [(float(start_xy[0]), float(start_xy[1]))]

    @property
    def start_xy(self) -> tuple[float, float]:
        """Where the vehicle started."""
        return self._points[0]

    def __len__(self) -> int:
        return len(self._points)

    def extend(self, path_xy: npt.NDArray[np.float32]) -> None:
        """Add an (n, 2) polyline driven from the last point (a repeat of it is skipped)."""
        for x, y in np.asarray(path_xy, dtype=np.float64).reshape(-1, 2):
            point = (float(x), float(y))
            if point != self._points[-1]:
                self._points.append(point)
        while len(self._points) > self.max_points:
            # Every other interior point goes; the start and the latest point stay.
            self._points = [*self._points[:-1:2], self._points[-1]]

    def array(self) -> npt.NDArray[np.float32]:
        """The path as an (n, 2) float32 array, the start first."""
        return np.asarray(self._points, dtype=np.float32).reshape(-1, 2)
