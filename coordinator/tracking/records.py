"""A robot's record on the wire, and the decision a robot makes from the records it gathered.

Peer to peer (thesis ch. 3; Sung et al. 1706.02245), each robot floods its *record* (its
``Robot``: primitives and sensing edges) for ``rounds_needed(h)`` = 3 h rounds, then runs
``layered.local_decision`` on the view merged from every record it holds. A record travels
as the codec payload of a :class:`~protocol.messages_tracking.TrackRecord`, so one that is
malformed is refused by the decoder with a ``ProtocolError`` (``DecodeError``,
``FieldError``, ...). :class:`LayeredDecider` is the decider a tracking peer
(``agents.tracking_peer.LocalDecider``) is given.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from coordinator.tracking.errors import TrackingError
from coordinator.tracking.layered import LocalDecision, local_decision
from coordinator.tracking.model import Primitive, Robot
from coordinator.tracking.views import merge_records
from protocol.codec import decode, encode
from protocol.messages_tracking import TrackRecord

__all__ = ["LayeredDecider", "decode_robot", "encode_robot"]


def encode_robot(robot: Robot) -> bytes:
    """The robot's record as a codec payload (weights travel as exact doubles)."""
    return encode(
        TrackRecord.pack(
            robot.robot_id,
            [(p.primitive_id, p.robot_weight, p.sensing) for p in robot.primitives],
        )
    )


def decode_robot(payload: bytes) -> Robot:
    """Inverse of ``encode_robot``.

    Raises:
        ProtocolError: the payload is not a valid ``TrackRecord`` (the subclass says why).
    """
    record = decode(payload, TrackRecord)
    return Robot(
        robot_id=record.robot_id,
        primitives=tuple(
            Primitive(primitive_id=p, robot_weight=a, sensing=sensing)
            for p, a, sensing in record.primitives()
        ),
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class LayeredDecider:
    """Decides with the layered local algorithm on the view merged from the records."""

    h: int
    epsilon: float

    def decide(self, own_id: str, records: Mapping[str, bytes]) -> LocalDecision:
        """``local_decision`` of robot ``own_id`` on the view of every record it holds.

        Raises:
            ProtocolError: a record does not decode.
            TrackingError: a record is filed under another robot's id, or two conflict.
        """
        robots = []
        for key in sorted(records):
            robot = decode_robot(records[key])
            if str(robot.robot_id) != key:
                raise TrackingError(f"the record sent as robot {key!r} is robot {robot.robot_id}'s")
            robots.append(robot)
        return local_decision(int(own_id), merge_records(robots), self.h, self.epsilon)
