"""The status fields added for recovery and run outcomes (issue 8): the driven path and odometry
an agent sends, and how the coordinator's "done" says the run ended."""

from __future__ import annotations

import numpy as np
import pytest

from protocol import codec
from protocol.errors import FieldError, OversizedError
from protocol.messages import MAX_STATUS_PATH_POINTS, AgentStatus, CoordStatus


def _status(**fields: object) -> AgentStatus:
    base: dict[str, object] = {
        "agent_id": "ugv1",
        "kind": "ugv",
        "state": "ready",
        "epoch": 1,
        "stamp_s": 0.0,
        "x_m": 1.0,
        "y_m": 1.0,
    }
    return AgentStatus(**(base | fields))  # type: ignore[arg-type]


def test_a_status_with_a_driven_path_round_trips() -> None:
    """The path and odometry survive the codec unchanged."""
    path = np.array([[-9.95, 9.05], [-8.0, 9.0], [1.0, 1.0]], dtype=np.float32)
    status = _status(distance_m=12.5, path_xy=path)
    back = codec.decode(codec.encode(status), AgentStatus)
    assert back == status and np.array_equal(back.path_xy, path)


def test_a_status_path_past_its_cap_is_refused() -> None:
    """A status carries a decimated path: more than MAX_STATUS_PATH_POINTS is refused."""
    path = np.zeros((MAX_STATUS_PATH_POINTS + 1, 2), dtype=np.float32)
    with pytest.raises(OversizedError, match="decimate"):
        _status(path_xy=path)


def test_a_done_status_round_trips_its_outcome_and_reason() -> None:
    """A "done" carries how the run ended and why."""
    done = CoordStatus(iteration=0, state="done", outcome="failed", reason="only 1 of 2 joined")
    assert codec.decode(codec.encode(done), CoordStatus) == done


def test_an_outcome_before_the_end_is_refused() -> None:
    """Only a "done" says how the run ended."""
    with pytest.raises(FieldError, match="outcome"):
        CoordStatus(iteration=3, state="running", outcome="completed")
