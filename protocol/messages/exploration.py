"""The exploration iteration's orders and answers: assignments and reports."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Final, Literal

import numpy as np
import numpy.typing as npt

from protocol.errors import FieldError
from protocol.messages._checks import (
    check_id,
    finite,
    member,
    non_negative,
    same_fields,
    travelled_path,
)

Outcome = Literal["reached", "horizon", "unreachable", "idle", "failed"]
OUTCOMES: Final = ("reached", "horizon", "unreachable", "idle", "failed")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Assignment:
    """The coordinator's order to one agent for one iteration.

    ``has_goal`` false means "hold position"; ``map_seq`` is the sequence number of the
    coordinator's map broadcast the plan was made on, so the agent plans on the same map.
    ``path_xy`` is the (n, 2) polyline the coordinator planned to the goal (the vertices of
    its fine-cell path, from the robot's start cell); empty: the agent plans its own path.
    ``max_distance_m`` is how far to drive along it this iteration (0: the agent's own
    horizon): the coordinator sends an active MAV its whole flight, and a MAV following its
    UGV the UGV's horizon plus the way to it.

    ``issuer`` and ``epoch`` name the planning authority that made the order: the planner's
    id (:data:`protocol.keys.COORD_ID` for the central coordinator, a team leader's agent id
    for the planner that leader hosts) and its planner epoch, which is raised whenever the
    authority over an agent changes (docs/teams.md, "Planning authority"). An agent takes
    orders only from the highest (epoch, issuer) it has accepted, so a stale leader's order
    that arrives after the hand-back is rejected (:mod:`agents.authority`).
    """

    iteration: int
    agent_id: str
    has_goal: bool
    issuer: str
    epoch: int
    goal_x_m: float = 0.0
    goal_y_m: float = 0.0
    goal_z_m: float = 0.0
    expires_s: float = 0.0
    map_seq: int = -1
    frontier_id: int = -1
    role: str = "explore"
    max_distance_m: float = 0.0
    path_xy: npt.NDArray[np.float32] = field(
        default_factory=lambda: np.zeros((0, 2), dtype=np.float32)
    )

    ARRAY_DTYPES: ClassVar[dict[str, str]] = {"path_xy": "<f4"}

    def __post_init__(self) -> None:
        check_id(self.agent_id)
        check_id(self.issuer, "issuer")
        if self.iteration < 0:
            raise FieldError(f"iteration must be >= 0, got {self.iteration}")
        if self.epoch < 0:
            raise FieldError(f"epoch (the planner epoch) must be >= 0, got {self.epoch}")
        for name in ("goal_x_m", "goal_y_m", "goal_z_m"):
            finite(name, getattr(self, name))
        non_negative("expires_s", self.expires_s)
        non_negative("max_distance_m", self.max_distance_m)
        if self.map_seq < -1 or self.frontier_id < -1:
            raise FieldError("map_seq and frontier_id must be >= -1 (-1: none)")
        if not self.role:
            raise FieldError("role must be a non-empty name such as 'explore'")
        path = travelled_path("path_xy", self.path_xy)
        if path.shape[0] and not self.has_goal:
            raise FieldError("path_xy must be empty when there is no goal (hold position)")
        if path.shape[0] == 1:
            raise FieldError("path_xy needs at least two points (or none)")
        object.__setattr__(self, "path_xy", path)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Assignment):
            return NotImplemented
        return same_fields(self, other, _ASSIGNMENT_SCALARS, ("path_xy",))

    __hash__ = None  # type: ignore[assignment]  # holds arrays: not hashable


_ASSIGNMENT_SCALARS: Final = (
    "iteration",
    "agent_id",
    "has_goal",
    "issuer",
    "epoch",
    "goal_x_m",
    "goal_y_m",
    "goal_z_m",
    "expires_s",
    "map_seq",
    "frontier_id",
    "role",
    "max_distance_m",
)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Report:
    """What an agent did in one iteration; ``path_xy`` is the (n, 2) polyline it drove."""

    iteration: int
    agent_id: str
    epoch: int
    outcome: Outcome
    distance_m: float
    total_distance_m: float
    last_map_seq: int
    x_m: float
    y_m: float
    yaw_rad: float = 0.0
    stamp_s: float = 0.0
    path_xy: npt.NDArray[np.float32] = field(
        default_factory=lambda: np.zeros((0, 2), dtype=np.float32)
    )

    ARRAY_DTYPES: ClassVar[dict[str, str]] = {"path_xy": "<f4"}

    def __post_init__(self) -> None:
        check_id(self.agent_id)
        if self.iteration < 0 or self.epoch < 0:
            raise FieldError("iteration and epoch must be >= 0")
        member("outcome", self.outcome, OUTCOMES)
        non_negative("distance_m", self.distance_m)
        non_negative("total_distance_m", self.total_distance_m)
        if self.last_map_seq < -1:
            raise FieldError(f"last_map_seq must be >= -1, got {self.last_map_seq}")
        for name in ("x_m", "y_m", "yaw_rad", "stamp_s"):
            finite(name, getattr(self, name))
        object.__setattr__(self, "path_xy", travelled_path("path_xy", self.path_xy))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Report):
            return NotImplemented
        return same_fields(self, other, _REPORT_SCALARS, ("path_xy",))

    __hash__ = None  # type: ignore[assignment]  # holds arrays: not hashable


_REPORT_SCALARS: Final = (
    "iteration",
    "agent_id",
    "epoch",
    "outcome",
    "distance_m",
    "total_distance_m",
    "last_map_seq",
    "x_m",
    "y_m",
    "yaw_rad",
    "stamp_s",
)
