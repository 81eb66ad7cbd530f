"""Who is where and in what state: poses, agent status and the coordinator's run state."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, Final, Literal

import numpy as np
import numpy.typing as npt

from protocol.errors import FieldError, OversizedError
from protocol.messages._checks import (
    check_id,
    finite,
    member,
    non_negative,
    same_fields,
    travelled_path,
)

AgentKind = Literal["ugv", "mav"]
AGENT_KINDS: Final = ("ugv", "mav")
AgentState = Literal["starting", "ready", "moving", "idle", "passive", "active", "done"]
AGENT_STATES: Final = ("starting", "ready", "moving", "idle", "passive", "active", "done")
RunState = Literal["waiting", "running", "done"]
RUN_STATES: Final = ("waiting", "running", "done")
#: How a run ended ('' while it runs): it completed, was stopped on purpose (a signal, the
#: iteration limit, goals no allotment can take) or failed (agents that did not join, or
#: never came back).
RunOutcome = Literal["", "completed", "stopped", "failed"]
RUN_OUTCOMES: Final = ("", "completed", "stopped", "failed")
RefusalReason = Literal["world", "duplicate-id"]
REFUSAL_REASONS: Final = ("world", "duplicate-id")
#: Longest world fingerprint carried (a hex digest, e.g. 16 characters of a sha256).
MAX_WORLD_ID: Final = 64
#: Longest human-readable detail of a refusal, or reason of a run's end.
MAX_DETAIL: Final = 1000
#: Most points of the driven path an agent status carries (agents decimate theirs below it).
MAX_STATUS_PATH_POINTS: Final = 1024


@dataclass(frozen=True, slots=True, kw_only=True)
class Pose:
    """Where an agent is, in a named frame, at a stamp (seconds of the run's clock)."""

    agent_id: str
    stamp_s: float
    x_m: float
    y_m: float
    z_m: float = 0.0
    yaw_rad: float = 0.0
    frame: str = "map"

    def __post_init__(self) -> None:
        check_id(self.agent_id)
        # Poses are the most frequent message: check all five numbers in one pass.
        if not all(map(math.isfinite, (self.stamp_s, self.x_m, self.y_m, self.z_m, self.yaw_rad))):
            for name in ("stamp_s", "x_m", "y_m", "z_m", "yaw_rad"):
                finite(name, getattr(self, name))
        if not self.frame:
            raise FieldError("frame must be a non-empty frame name such as 'map'")


def is_world_id(value: str) -> bool:
    """Whether ``value`` can be a world fingerprint: '' or 1-MAX_WORLD_ID lowercase hex."""
    return len(value) <= MAX_WORLD_ID and all(c in "0123456789abcdef" for c in value)


def _check_world_id(world_id: str) -> None:
    if not is_world_id(world_id):
        raise FieldError(
            f"world_id must be at most {MAX_WORLD_ID} lowercase hex digits ('' = unchecked), "
            f"got {world_id[:80]!r}"
        )


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class AgentStatus:
    """An agent's identity and state; ``epoch`` changes every time the process starts.

    The join handshake reads ``world_id`` (the fingerprint of the map the agent simulates or
    localises in; '' = not checked) and ``zid`` (the bus session that holds the agent's
    liveliness token; '' = unknown), so a coordinator can refuse an agent on another world
    or a second live process with the same id. ``last_iteration`` is the last iteration the
    agent executed (-1: none), which a restarted coordinator continues after.

    ``planner_epoch`` and ``planner_issuer`` are the planning authority whose orders the
    agent takes now (the highest (epoch, issuer) it accepted; -1 and '': none yet): a
    restarted coordinator, or one taking back a team, numbers its orders above them.
    ``team`` is the team the coordinator's last membership put the agent in (-1: none).

    ``distance_m`` is the process's odometry so far; ``path_xy`` is the (n, 2) polyline it
    drove from its start pose (its first point; decimated, at most
    :data:`MAX_STATUS_PATH_POINTS`), or empty: an agent sends it until a coordinator gives it
    work, so a coordinator restarted mid-run starts its record of the agent from the true
    start and the path driven under the coordinator before it.
    """

    agent_id: str
    kind: AgentKind
    state: AgentState
    epoch: int
    stamp_s: float
    x_m: float
    y_m: float
    z_m: float = 0.0
    last_map_seq: int = -1
    last_iteration: int = -1
    world_id: str = ""
    zid: str = ""
    planner_epoch: int = -1
    planner_issuer: str = ""
    team: int = -1
    distance_m: float = 0.0
    path_xy: npt.NDArray[np.float32] = field(
        default_factory=lambda: np.zeros((0, 2), dtype=np.float32)
    )

    ARRAY_DTYPES: ClassVar[dict[str, str]] = {"path_xy": "<f4"}

    def __post_init__(self) -> None:
        check_id(self.agent_id)
        member("kind", self.kind, AGENT_KINDS)
        member("state", self.state, AGENT_STATES)
        if self.epoch < 0:
            raise FieldError(f"epoch must be >= 0, got {self.epoch}")
        for name in ("stamp_s", "x_m", "y_m", "z_m"):
            finite(name, getattr(self, name))
        if self.last_map_seq < -1:
            raise FieldError(f"last_map_seq must be >= -1 (-1: none yet), got {self.last_map_seq}")
        if self.last_iteration < -1:
            raise FieldError(
                f"last_iteration must be >= -1 (-1: none yet), got {self.last_iteration}"
            )
        _check_world_id(self.world_id)
        if self.zid:
            check_id(self.zid, "zid")
        if self.planner_epoch < -1 or self.team < -1:
            raise FieldError(
                f"planner_epoch and team must be >= -1 (-1: none), got {self.planner_epoch}, "
                f"{self.team}"
            )
        if (self.planner_epoch >= 0) != bool(self.planner_issuer):
            raise FieldError(
                "planner_issuer names the authority of planner_epoch: both set or neither "
                f"(-1 and ''), got {self.planner_epoch}, {self.planner_issuer!r}"
            )
        if self.planner_issuer:
            check_id(self.planner_issuer, "planner_issuer")
        non_negative("distance_m", self.distance_m)
        path = travelled_path("path_xy", self.path_xy)
        if path.shape[0] > MAX_STATUS_PATH_POINTS:
            raise OversizedError(
                f"path_xy of a status holds at most {MAX_STATUS_PATH_POINTS} points, got "
                f"{path.shape[0]}: decimate it"
            )
        object.__setattr__(self, "path_xy", path)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, AgentStatus):
            return NotImplemented
        return same_fields(self, other, _STATUS_SCALARS, ("path_xy",))

    __hash__ = None  # type: ignore[assignment]  # holds an array: not hashable


_STATUS_SCALARS: Final = (
    "agent_id",
    "kind",
    "state",
    "epoch",
    "stamp_s",
    "x_m",
    "y_m",
    "z_m",
    "last_map_seq",
    "last_iteration",
    "world_id",
    "zid",
    "planner_epoch",
    "planner_issuer",
    "team",
    "distance_m",
)


@dataclass(frozen=True, slots=True, kw_only=True)
class Refusal:
    """The coordinator's answer to an agent process it will not plan for.

    Sent on the coordinator's status stream, in order with its run state; ``epoch`` and
    ``zid`` (its bus session, '' if unknown) name the process refused, so that of two
    processes with one id only the refused one acts on it.
    """

    agent_id: str
    epoch: int
    reason: RefusalReason
    detail: str
    zid: str = ""

    def __post_init__(self) -> None:
        check_id(self.agent_id)
        if self.epoch < 0:
            raise FieldError(f"epoch must be >= 0, got {self.epoch}")
        if self.zid:
            check_id(self.zid, "zid")
        member("reason", self.reason, REFUSAL_REASONS)
        if not self.detail or len(self.detail) > MAX_DETAIL:
            raise FieldError(f"detail must be 1-{MAX_DETAIL} characters, got {len(self.detail)}")


@dataclass(frozen=True, slots=True, kw_only=True)
class CoordStatus:
    """The coordinator's run state, broadcast every iteration and when the run ends.

    The same message answers a query on the status key, so an agent that missed a
    broadcast (a partition, a router restart) reads the state again; ``epoch`` is the
    coordinator process's. A "done" says how the run ended: ``outcome`` (see
    :data:`RunOutcome`; '' from a coordinator that does not say) and ``reason``, a short
    human-readable why ('' for a completed run).
    """

    iteration: int
    state: RunState
    stamp_s: float = 0.0
    agents: tuple[str, ...] = ()
    epoch: int = 0
    outcome: RunOutcome = ""
    reason: str = ""

    def __post_init__(self) -> None:
        if self.iteration < 0 or self.epoch < 0:
            raise FieldError(
                f"iteration and epoch must be >= 0, got {self.iteration}, {self.epoch}"
            )
        member("state", self.state, RUN_STATES)
        member("outcome", self.outcome, RUN_OUTCOMES)
        if self.outcome and self.state != "done":
            raise FieldError(
                f"outcome says how a run ended: only with state 'done', got state "
                f"{self.state!r}, outcome {self.outcome!r}"
            )
        if len(self.reason) > MAX_DETAIL:
            raise FieldError(f"reason must be at most {MAX_DETAIL} characters")
        finite("stamp_s", self.stamp_s)
        for agent in self.agents:
            check_id(agent)
