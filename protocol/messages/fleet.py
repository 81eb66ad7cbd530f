"""Who is where and in what state: poses, agent status and the coordinator's run state."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final, Literal

from protocol.errors import FieldError
from protocol.messages._checks import check_id, finite, member

AgentKind = Literal["ugv", "mav"]
AGENT_KINDS: Final = ("ugv", "mav")
AgentState = Literal["starting", "ready", "moving", "idle", "passive", "active", "done"]
AGENT_STATES: Final = ("starting", "ready", "moving", "idle", "passive", "active", "done")
RunState = Literal["waiting", "running", "done"]
RUN_STATES: Final = ("waiting", "running", "done")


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


@dataclass(frozen=True, slots=True, kw_only=True)
class AgentStatus:
    """An agent's identity and state; ``epoch`` changes every time the process starts."""

    agent_id: str
    kind: AgentKind
    state: AgentState
    epoch: int
    stamp_s: float
    x_m: float
    y_m: float
    z_m: float = 0.0
    last_map_seq: int = -1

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


@dataclass(frozen=True, slots=True, kw_only=True)
class CoordStatus:
    """The coordinator's run state, broadcast every iteration and when the run ends."""

    iteration: int
    state: RunState
    stamp_s: float = 0.0
    agents: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.iteration < 0:
            raise FieldError(f"iteration must be >= 0, got {self.iteration}")
        member("state", self.state, RUN_STATES)
        finite("stamp_s", self.stamp_s)
        for agent in self.agents:
            check_id(agent)
