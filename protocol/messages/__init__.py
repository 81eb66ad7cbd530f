"""Message types of the tandem bus, one module per responsibility.

Every message is a frozen, slotted, keyword-only dataclass that validates itself, so an
object that exists is well formed: a decoder that builds one from wire data rejects NaN
poses, negative sequence numbers or cell indices off the grid with a :class:`FieldError`.
Cell arrays travel as packed little-endian bytes (see :mod:`protocol.codec`), never as
lists of Python ints. A new message type is added to :data:`MESSAGE_TYPES` (and to
:data:`Message`), which is what the codec reads.
"""

from __future__ import annotations

from typing import Final

from protocol.messages._checks import MAX_PATH_POINTS
from protocol.messages.exploration import OUTCOMES, Assignment, Outcome, Report
from protocol.messages.fleet import (
    AGENT_KINDS,
    AGENT_STATES,
    MAX_STATUS_PATH_POINTS,
    REFUSAL_REASONS,
    RUN_OUTCOMES,
    RUN_STATES,
    AgentKind,
    AgentState,
    AgentStatus,
    CoordStatus,
    Pose,
    Refusal,
    RefusalReason,
    RunOutcome,
    RunState,
    is_world_id,
)
from protocol.messages.inspection import InspectionReport, Route
from protocol.messages.mapping import DETECTED, LAYERS, MAX_DELTA_CELLS, Layer, MapDelta
from protocol.messages.teams import (
    MAX_SETTINGS_BYTES,
    MAX_TEAM_AGENTS,
    PlannerSettings,
    TeamMembership,
)
from protocol.messages.tracking import MAX_TRACK_BYTES, MAX_TRACK_RECORDS, TrackRound
from protocol.messages_tracking import TrackRecord

__all__ = [
    "AGENT_KINDS",
    "AGENT_STATES",
    "DETECTED",
    "LAYERS",
    "MAX_DELTA_CELLS",
    "MAX_PATH_POINTS",
    "MAX_SETTINGS_BYTES",
    "MAX_STATUS_PATH_POINTS",
    "MAX_TEAM_AGENTS",
    "MAX_TRACK_BYTES",
    "MAX_TRACK_RECORDS",
    "MESSAGE_TYPES",
    "OUTCOMES",
    "REFUSAL_REASONS",
    "RUN_OUTCOMES",
    "RUN_STATES",
    "AgentKind",
    "AgentState",
    "AgentStatus",
    "Assignment",
    "CoordStatus",
    "InspectionReport",
    "Layer",
    "MapDelta",
    "Message",
    "Outcome",
    "PlannerSettings",
    "Pose",
    "Refusal",
    "RefusalReason",
    "Report",
    "Route",
    "RunOutcome",
    "RunState",
    "TeamMembership",
    "TrackRound",
    "is_world_id",
]

Message = (
    Pose
    | AgentStatus
    | MapDelta
    | Assignment
    | Report
    | Route
    | InspectionReport
    | CoordStatus
    | TrackRound
    | TrackRecord
    | Refusal
    | TeamMembership
    | PlannerSettings
)
MESSAGE_TYPES: Final[tuple[type[Message], ...]] = (
    Pose,
    AgentStatus,
    MapDelta,
    Assignment,
    Report,
    Route,
    InspectionReport,
    CoordStatus,
    TrackRound,
    TrackRecord,
    Refusal,
    TeamMembership,
    PlannerSettings,
)
