"""Robot records on the codec: exact round trips, malformed records refused, the decider."""

from __future__ import annotations

from typing import Any

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coordinator.tracking.errors import TrackingError
from coordinator.tracking.generator import random_instance
from coordinator.tracking.layered import local_decision
from coordinator.tracking.model import Primitive, Robot
from coordinator.tracking.records import LayeredDecider, decode_robot, encode_robot
from coordinator.tracking.views import cut_view, rounds_needed
from protocol.codec import SCHEMA_VERSION, encode
from protocol.errors import DecodeError, FieldError, OversizedError, UnknownMessageError
from protocol.messages import TrackRound
from protocol.messages_tracking import MAX_RECORD_PRIMITIVES, TrackRecord

ROBOT = Robot(
    robot_id=7,
    primitives=(
        Primitive(primitive_id=3, robot_weight=0.5, sensing=((1, 2.0), (4, 0.1))),
        Primitive(primitive_id=9, sensing=()),
    ),
)


def _fields(**changes: Any) -> dict[str, Any]:
    """ROBOT's record as wire fields (packed arrays), with some fields replaced."""
    body = {
        "robot_id": 7,
        "primitive_ids": np.array([3, 9], "<i8").tobytes(),
        "robot_weights": np.array([0.5, 1.0], "<f8").tobytes(),
        "edge_counts": np.array([2, 0], "<u4").tobytes(),
        "edge_targets": np.array([1, 4], "<i8").tobytes(),
        "edge_weights": np.array([2.0, 0.1], "<f8").tobytes(),
    }
    body.update(changes)
    return body


def _payload(body: dict[str, Any], name: str = "TrackRecord") -> bytes:
    packed: bytes = msgpack.packb([SCHEMA_VERSION, name, body])
    return packed


@st.composite
def robots(draw: st.DrawFn) -> Robot:
    """A robot with 1-4 primitives, each sensing up to 5 targets with positive weights."""
    n = draw(st.integers(1, 4))
    pids = sorted(draw(st.sets(st.integers(0, 2**40), min_size=n, max_size=n)))
    weight = st.floats(min_value=1e-6, max_value=1e6, allow_nan=False)
    prims = []
    for pid in pids:
        targets = sorted(draw(st.sets(st.integers(0, 10_000), max_size=5)))
        prims.append(
            Primitive(
                primitive_id=pid,
                robot_weight=draw(weight),
                sensing=tuple((t, draw(weight)) for t in targets),
            )
        )
    return Robot(robot_id=draw(st.integers(0, 2**40)), primitives=tuple(prims))


@settings(max_examples=60, deadline=None)
@given(robot=robots())
def test_record_round_trip_is_exact(robot: Robot) -> None:
    """Any robot survives the codec unchanged, weights to the last bit."""
    assert decode_robot(encode_robot(robot)) == robot


def test_hand_built_payload_decodes_to_the_robot() -> None:
    """The wire layout (flat arrays, edges primitive by primitive) is the documented one."""
    assert decode_robot(_payload(_fields())) == ROBOT


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"primitive_ids": np.array([9, 3], "<i8").tobytes()}, "strictly increasing"),
        ({"primitive_ids": np.array([3, 3], "<i8").tobytes()}, "strictly increasing"),
        ({"primitive_ids": np.array([-1, 9], "<i8").tobytes()}, ">= 0"),
        ({"robot_weights": np.array([0.5, 0.0], "<f8").tobytes()}, "robot_weights"),
        ({"robot_weights": np.array([0.5, np.nan], "<f8").tobytes()}, "robot_weights"),
        ({"edge_weights": np.array([2.0, -0.1], "<f8").tobytes()}, "edge_weights"),
        ({"edge_weights": np.array([2.0, np.inf], "<f8").tobytes()}, "edge_weights"),
        ({"edge_targets": np.array([4, 1], "<i8").tobytes()}, "within each primitive"),
        ({"edge_targets": np.array([1, 1], "<i8").tobytes()}, "within each primitive"),
        ({"edge_targets": np.array([1, -4], "<i8").tobytes()}, "edge_targets"),
        ({"edge_counts": np.array([1, 0], "<u4").tobytes()}, "add up to 1"),
        ({"edge_counts": np.array([2], "<u4").tobytes()}, "one of each per primitive"),
        ({"robot_id": -1}, "robot_id"),
        ({"robot_id": True}, "robot_id"),
        ({"robot_id": "7"}, "robot_id"),
        ({"primitive_ids": b"\x00" * 7}, "multiple of 8"),
        ({"primitive_ids": [3, 9]}, "packed bytes"),
        ({"sensing": []}, "no field"),
    ],
)
def test_malformed_record_is_a_field_error(changes: dict[str, Any], match: str) -> None:
    """A record that breaks a rule of the model is refused by the decoder with FieldError."""
    with pytest.raises(FieldError, match=match):
        decode_robot(_payload(_fields(**changes)))


def test_record_without_primitives_is_refused() -> None:
    """A robot must have a primitive; an empty record is a FieldError."""
    empty = _fields(
        primitive_ids=b"", robot_weights=b"", edge_counts=b"", edge_targets=b"", edge_weights=b""
    )
    with pytest.raises(FieldError, match="at least one"):
        decode_robot(_payload(empty))


def test_record_missing_a_field_is_refused() -> None:
    """Every array is required."""
    body = _fields()
    del body["edge_weights"]
    with pytest.raises(FieldError, match="edge_weights is missing"):
        decode_robot(_payload(body))


def test_oversized_record_is_refused() -> None:
    """More primitives than a record may hold is an OversizedError."""
    n = MAX_RECORD_PRIMITIVES + 1
    big = _fields(
        primitive_ids=np.arange(n, dtype="<i8").tobytes(),
        robot_weights=np.ones(n, "<f8").tobytes(),
        edge_counts=np.zeros(n, "<u4").tobytes(),
        edge_targets=b"",
        edge_weights=b"",
    )
    with pytest.raises(OversizedError, match="primitives"):
        decode_robot(_payload(big))


def test_bytes_that_are_not_a_record_are_refused() -> None:
    """Garbage is a DecodeError; another message type is an UnknownMessageError."""
    with pytest.raises(DecodeError, match="msgpack"):
        decode_robot(b"\xc1")
    with pytest.raises(DecodeError):
        decode_robot(b"\x01")
    other = encode(TrackRound.pack("a", 0, 0, {}))
    with pytest.raises(UnknownMessageError, match="TrackRecord"):
        decode_robot(other)


def test_pack_refuses_ids_beyond_64_bits() -> None:
    """An id that does not fit the wire's int64 is a FieldError, not an overflow."""
    with pytest.raises(FieldError, match="64 bits"):
        TrackRecord.pack(0, [(2**64, 1.0, ())])


def test_decider_equals_the_decision_on_the_cut_view() -> None:
    """Deciding on every record of a 3h-hop view gives local_decision on cut_view."""
    rng = np.random.default_rng(5)
    prob = random_instance(rng, robots=6, targets=9, degree=2.0, weighted=True)
    own = prob.robots[0].robot_id
    view = cut_view(prob, own, rounds_needed(1))
    records = {str(r.robot_id): encode_robot(r) for r in view.robots}
    got = LayeredDecider(h=1, epsilon=0.1).decide(str(own), records)
    assert got == local_decision(own, view, 1, 0.1)


def test_decider_refuses_a_record_filed_under_another_id() -> None:
    """A record sent as robot 8 that holds robot 7 is a TrackingError."""
    with pytest.raises(TrackingError, match="sent as robot '8'"):
        LayeredDecider(h=1, epsilon=0.1).decide(
            "7", {"7": encode_robot(ROBOT), "8": encode_robot(ROBOT)}
        )


def test_decider_refuses_a_malformed_record() -> None:
    """One record that does not decode stops the decision with the codec's error."""
    with pytest.raises(DecodeError):
        LayeredDecider(h=1, epsilon=0.1).decide("7", {"7": encode_robot(ROBOT), "8": b"\xc1"})
