"""The tandem wire: messages, codec, key expressions, errors, the bus port and owner loop."""

from protocol.codec import SCHEMA_VERSION, decode, encode
from protocol.errors import (
    AuthorityError,
    BusError,
    ConflictingIssuerError,
    DecodeError,
    FieldError,
    KeyExprError,
    OversizedError,
    ProtocolError,
    SchemaVersionError,
    StaleEpochError,
    UnknownMessageError,
)
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from protocol.loop import OwnerLoop, Presence
from protocol.messages import (
    AgentStatus,
    Assignment,
    CoordStatus,
    InspectionReport,
    MapDelta,
    Message,
    Pose,
    Report,
    Route,
    TeamMembership,
)
from protocol.port import BusPort, Envelope, Inbox

__all__ = [
    "FREE",
    "OCCUPIED",
    "SCHEMA_VERSION",
    "UNKNOWN",
    "AgentStatus",
    "Assignment",
    "AuthorityError",
    "BusError",
    "BusPort",
    "ConflictingIssuerError",
    "CoordStatus",
    "DecodeError",
    "Envelope",
    "FieldError",
    "GridGeometry",
    "Inbox",
    "InspectionReport",
    "KeyExprError",
    "MapDelta",
    "Message",
    "OversizedError",
    "OwnerLoop",
    "Pose",
    "Presence",
    "ProtocolError",
    "Report",
    "Route",
    "SchemaVersionError",
    "StaleEpochError",
    "TeamMembership",
    "UnknownMessageError",
    "decode",
    "encode",
]
