"""Codec round trips and rejection of malformed payloads."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import codec
from protocol.errors import (
    DecodeError,
    FieldError,
    OversizedError,
    SchemaVersionError,
    UnknownMessageError,
)
from protocol.grid import GridGeometry
from protocol.messages import (
    MAX_DELTA_CELLS,
    AgentStatus,
    Assignment,
    CoordStatus,
    InspectionReport,
    MapDelta,
    Message,
    Pose,
    Refusal,
    Report,
    Route,
)

GEO = GridGeometry(width=20, height=10, resolution_m=0.1, origin_x_m=-1.0, origin_y_m=2.0)
finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6)
ids = st.from_regex(r"[A-Za-z0-9_\-]{1,12}", fullmatch=True)
#: The planning authority of the assignments these tests build.
ORDER_BY: dict[str, object] = {"issuer": "coord", "epoch": 0}


def _delta(idx: list[int], values: list[int], **kw: object) -> MapDelta:
    fields: dict[str, object] = {
        "agent_id": "ugv1",
        "epoch": 3,
        "seq": 7,
        "layer": "floor",
        "geometry": GEO,
        "indices": np.array(idx, dtype=np.uint32),
        "values": np.array(values, dtype=np.int8),
    }
    fields.update(kw)
    return MapDelta(**fields)  # type: ignore[arg-type]  # test helper forwards fields


@given(agent=ids, stamp=finite, x=finite, y=finite, yaw=finite)
def test_pose_round_trip(agent: str, stamp: float, x: float, y: float, yaw: float) -> None:
    """Any valid pose decodes to an equal pose."""
    pose = Pose(agent_id=agent, stamp_s=stamp, x_m=x, y_m=y, yaw_rad=yaw)
    assert codec.decode(codec.encode(pose), Pose) == pose


@given(cells=st.sets(st.integers(0, GEO.size - 1), max_size=GEO.size), data=st.data())
def test_map_delta_round_trip(cells: set[int], data: st.DataObject) -> None:
    """A delta with any sorted cell set and values decodes to an equal delta."""
    idx = sorted(cells)
    values = data.draw(
        st.lists(st.sampled_from([-1, 0, 100]), min_size=len(idx), max_size=len(idx))
    )
    delta = _delta(idx, values)
    assert codec.decode(codec.encode(delta), MapDelta) == delta


def test_other_messages_round_trip() -> None:
    """Status (with its handshake fields), refusal, assignment, report and coordinator
    status survive encoding."""
    messages: list[Message] = [
        AgentStatus(agent_id="a", kind="mav", state="ready", epoch=1, stamp_s=0.5, x_m=1, y_m=2),
        Assignment(
            iteration=4,
            agent_id="a",
            has_goal=True,
            issuer="coord",
            epoch=0,
            goal_x_m=1.5,
            map_seq=3,
        ),
        Assignment(
            iteration=4,
            agent_id="a",
            has_goal=True,
            issuer="coord",
            epoch=0,
            goal_x_m=1.5,
            path_xy=np.array([[0.0, 0.0], [1.5, 0.0]], dtype=np.float32),
        ),
        Report(
            iteration=4,
            agent_id="a",
            epoch=1,
            outcome="horizon",
            distance_m=2.0,
            total_distance_m=9.0,
            last_map_seq=5,
            x_m=1,
            y_m=1,
            path_xy=np.arange(6, dtype=np.float32).reshape(3, 2),
        ),
        AgentStatus(
            agent_id="a",
            kind="ugv",
            state="moving",
            epoch=7,
            stamp_s=3.0,
            x_m=1,
            y_m=2,
            last_map_seq=4,
            last_iteration=3,
            world_id="0123456789abcdef",
            zid="b1f2",
        ),
        Refusal(agent_id="a", epoch=7, reason="duplicate-id", detail="id taken", zid="b1f2"),
        CoordStatus(iteration=2, state="done", agents=("a", "b")),
        CoordStatus(iteration=9, state="running", epoch=12),
        Route(
            plan_id=0,
            agent_id="a",
            path_xy=np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 0.5]]),
            stops=np.array([1], dtype=np.uint32),
            stop_yaw_rad=np.array([0.5]),
            stop_ids=np.array([7], dtype=np.uint32),
        ),
    ]
    for message in messages:
        assert codec.decode(codec.encode(message)) == message


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: _status(world_id="ABC"), "world_id"),
        (lambda: _status(world_id="a" * 65), "world_id"),
        (lambda: _status(zid="no/slash"), "zid"),
        (lambda: _status(last_iteration=-2), "last_iteration"),
        (lambda: Refusal(agent_id="a", epoch=1, reason="world", detail=""), "detail"),
        (lambda: Refusal(agent_id="a", epoch=1, reason="nope", detail="x"), "reason"),  # type: ignore[arg-type]
        (lambda: CoordStatus(iteration=0, state="done", epoch=-1), "epoch"),
    ],
)
def test_bad_handshake_fields(build: Callable[[], object], match: str) -> None:
    """Handshake fields are checked and the error names the field to fix."""
    with pytest.raises(FieldError, match=match):
        build()


def _status(**fields: Any) -> AgentStatus:
    base: dict[str, Any] = {
        "agent_id": "a",
        "kind": "ugv",
        "state": "ready",
        "epoch": 1,
        "stamp_s": 0.0,
        "x_m": 0.0,
        "y_m": 0.0,
    }
    return AgentStatus(**(base | fields))


def test_encoded_cells_are_packed_bytes() -> None:
    """A million-cell delta encodes to about 5 bytes per cell, not a list of ints."""
    geo = GridGeometry(width=1000, height=1000, resolution_m=0.05)
    idx = np.arange(1_000_000, dtype=np.uint32)
    delta = MapDelta(
        agent_id="u",
        epoch=0,
        seq=0,
        layer="floor",
        geometry=geo,
        indices=idx,
        values=np.zeros(idx.size, dtype=np.int8),
    )
    assert len(codec.encode(delta)) < 5_100_000


@settings(max_examples=50, deadline=None)
@given(cells=st.sets(st.integers(0, GEO.size - 1), max_size=60), strided=st.booleans())
def test_map_delta_wire_bytes_are_the_arrays_bytes(cells: set[int], strided: bool) -> None:
    """A delta encodes to the msgpack of its fields with each array as its bytes (any layout)."""
    base = np.array(sorted(cells), dtype=np.uint32)
    idx = np.repeat(base, 2)[::2] if strided else base  # a strided view of the same cells
    values = np.zeros(idx.size, dtype=np.int8)
    delta = MapDelta(agent_id="u1", epoch=2, seq=5, layer="floor", geometry=GEO,
                     indices=idx, values=values, stamp_s=1.5)  # fmt: skip
    body = {
        "agent_id": "u1", "epoch": 2, "seq": 5, "layer": "floor",
        "geometry": dataclasses.asdict(GEO),
        "indices": idx.astype("<u4").tobytes(), "values": values.tobytes(),
        "stamp_s": 1.5, "snapshot": False,
    }  # fmt: skip
    assert codec.encode(delta) == msgpack.packb([codec.SCHEMA_VERSION, "MapDelta", body])


@pytest.mark.parametrize(
    "payload",
    [
        b"",
        b"\xc1",
        b"\x93\x01",
        b"not msgpack at all \xff\xfe",
        msgpack.packb({"a": 1}),
        msgpack.packb([1, "Pose"]),
    ],
)
def test_garbage_is_a_decode_error(payload: bytes) -> None:
    """Truncated or non-envelope payloads raise DecodeError."""
    with pytest.raises(DecodeError):
        codec.decode(payload)


def test_wrong_schema_version() -> None:
    """A payload from another schema version is refused by name."""
    good = msgpack.unpackb(codec.encode(CoordStatus(iteration=0, state="waiting")))
    good[0] = codec.SCHEMA_VERSION + 1
    with pytest.raises(SchemaVersionError, match="schema version"):
        codec.decode(msgpack.packb(good))


def test_unknown_and_unexpected_type() -> None:
    """Unknown type names and a type other than the expected one are refused."""
    with pytest.raises(UnknownMessageError):
        codec.decode(msgpack.packb([codec.SCHEMA_VERSION, "Teleport", {}]))
    payload = codec.encode(CoordStatus(iteration=0, state="waiting"))
    with pytest.raises(UnknownMessageError, match="expected a Pose"):
        codec.decode(payload, Pose)


def _pose_body(**overrides: object) -> bytes:
    body: dict[str, object] = {"agent_id": "u1", "stamp_s": 0.0, "x_m": 1.0, "y_m": 2.0}
    body.update(overrides)
    return msgpack.packb([codec.SCHEMA_VERSION, "Pose", body])


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"x_m": "1.0"}, "must be a number"),
        ({"x_m": True}, "must be a number"),
        ({"x_m": math.nan}, "finite"),
        ({"y_m": math.inf}, "finite"),
        ({"agent_id": "a/b"}, "agent_id"),
        ({"agent_id": 7}, "must be a string"),
        ({"teleport": 1}, "no field"),
    ],
)
def test_bad_pose_fields(overrides: dict[str, object], match: str) -> None:
    """Wrong types, NaN/inf coordinates, bad ids and unknown fields are FieldErrors."""
    with pytest.raises(FieldError, match=match):
        codec.decode(_pose_body(**overrides), Pose)


def test_missing_field() -> None:
    """A required field that is absent is named."""
    payload = msgpack.packb([codec.SCHEMA_VERSION, "Pose", {"agent_id": "u1", "stamp_s": 0.0}])
    with pytest.raises(FieldError, match=r"Pose\.x_m is missing"):
        codec.decode(payload)


def _delta_payload(**overrides: object) -> bytes:
    body = msgpack.unpackb(codec.encode(_delta([1, 2], [0, 100])))[2]
    body.update(overrides)
    return msgpack.packb([codec.SCHEMA_VERSION, "MapDelta", body])


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"indices": np.array([1, 500], dtype="<u4").tobytes()}, "off the 20 x 10 grid"),
        ({"indices": np.array([2, 1], dtype="<u4").tobytes()}, "strictly increasing"),
        ({"indices": np.array([1, 1], dtype="<u4").tobytes()}, "strictly increasing"),
        ({"indices": b"\x01\x00\x00"}, "multiple of 4"),
        ({"values": np.array([0, 50], dtype="i1").tobytes()}, "-1, 0 or 100"),
        ({"values": np.array([0], dtype="i1").tobytes()}, "equal length"),
        ({"indices": [1, 2]}, "packed bytes"),
        ({"seq": -1}, ">= 0"),
        ({"layer": "attic"}, "layer"),
        ({"geometry": {"width": 0, "height": 1, "resolution_m": 0.1}}, "grid size"),
        ({"geometry": {"width": 2, "height": 1, "resolution_m": math.nan}}, "resolution_m"),
        ({"geometry": 5}, "grid geometry"),
    ],
)
def test_bad_map_delta(overrides: dict[str, object], match: str) -> None:
    """Off-grid, unsorted, mis-sized or mistyped cell arrays are FieldErrors."""
    with pytest.raises(FieldError, match=match):
        codec.decode(_delta_payload(**overrides), MapDelta)


def test_oversized_delta() -> None:
    """A delta with more cells than the limit is an OversizedError."""
    n = MAX_DELTA_CELLS + 1
    geo = GridGeometry(width=n, height=1, resolution_m=0.1)
    with pytest.raises(OversizedError):
        MapDelta(
            agent_id="u",
            epoch=0,
            seq=0,
            layer="floor",
            geometry=geo,
            indices=np.arange(n, dtype=np.uint32),
            values=np.zeros(n, dtype=np.int8),
        )


def test_oversized_payload() -> None:
    """A payload above the byte limit is refused before parsing."""
    with pytest.raises(OversizedError):
        codec.decode(b"\x00" * (codec.MAX_PAYLOAD_BYTES + 1))


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"path_xy": np.array([[0.0, math.nan], [1, 1]], dtype=np.float32)}, "finite"),
        ({"path_xy": np.array([[0.0, 0.0]], dtype=np.float32)}, "at least two points"),
        ({"path_xy": np.zeros((2, 2), dtype=np.float32), "has_goal": False}, "no goal"),
        ({"path_xy": np.zeros((2, 2), dtype=np.float64)}, "float32"),
    ],
)
def test_assignment_with_a_bad_path(fields: dict[str, object], match: str) -> None:
    """A planned path must be finite float32 points, two or more, and only with a goal."""
    with pytest.raises(FieldError, match=match):
        Assignment(iteration=0, agent_id="a", **{"has_goal": True, **ORDER_BY, **fields})  # type: ignore[arg-type]


def test_assignment_path_from_the_wire_is_checked() -> None:
    """A path of NaN bytes on the wire is refused at decoding, with the field named."""
    good = Assignment(
        iteration=0,
        agent_id="a",
        has_goal=True,
        issuer="coord",
        epoch=0,
        path_xy=np.zeros((2, 2), dtype=np.float32),
    )
    payload = codec.encode(good).replace(
        np.zeros(4, dtype="<f4").tobytes(), np.full(4, np.nan, dtype="<f4").tobytes()
    )
    with pytest.raises(FieldError, match="path_xy"):
        codec.decode(payload, Assignment)


def test_report_with_nan_path() -> None:
    """A report whose path holds NaN is refused."""
    path = np.array([[0.0, math.nan]], dtype=np.float32)
    with pytest.raises(FieldError, match="finite"):
        Report(
            iteration=0,
            agent_id="a",
            epoch=0,
            outcome="reached",
            distance_m=0.0,
            total_distance_m=0.0,
            last_map_seq=-1,
            x_m=0,
            y_m=0,
            path_xy=path,
        )


def _inspection_report(**kw: object) -> InspectionReport:
    fields: dict[str, object] = {
        "plan_id": 0,
        "agent_id": "robot1",
        "epoch": 1,
        "distance_m": 3.5,
        "x_m": 1.0,
        "y_m": 2.0,
        "path_xy": np.array([[0, 0], [1, 2]], dtype=np.float32),
        "seen_ids": np.array([0, 4, 9], dtype=np.uint32),
    }
    fields.update(kw)
    return InspectionReport(**fields)  # type: ignore[arg-type]  # test helper forwards fields


@given(
    seen=st.sets(st.integers(0, 2**32 - 1), max_size=50),
    path=st.lists(st.tuples(finite, finite), max_size=50),
    distance=st.floats(min_value=0, max_value=1e6),
)
def test_inspection_report_round_trip(
    seen: set[int], path: list[tuple[float, float]], distance: float
) -> None:
    """Any valid inspection report (seen ids, travelled path, distance) decodes equal."""
    report = _inspection_report(
        seen_ids=np.array(sorted(seen), dtype=np.uint32),
        path_xy=np.array(path, dtype=np.float32).reshape(-1, 2),
        distance_m=distance,
    )
    assert codec.decode(codec.encode(report), InspectionReport) == report


def _inspection_payload(**overrides: object) -> bytes:
    body = msgpack.unpackb(codec.encode(_inspection_report()))[2]
    body.update(overrides)
    return msgpack.packb([codec.SCHEMA_VERSION, "InspectionReport", body])


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"seen_ids": np.array([4, 0], dtype="<u4").tobytes()}, "strictly increasing"),
        ({"seen_ids": np.array([4, 4], dtype="<u4").tobytes()}, "strictly increasing"),
        ({"seen_ids": b"\x01\x00"}, "multiple of 4"),
        ({"path_xy": np.array([0, 1, 2], dtype="<f4").tobytes()}, r"\(x, y\) pairs"),
        ({"path_xy": np.array([0, np.nan], dtype="<f4").tobytes()}, "finite"),
        ({"distance_m": -1.0}, "distance_m must be >= 0"),
        ({"x_m": math.inf}, "finite"),
        ({"plan_id": -1}, "plan_id"),
        ({"agent_id": "a b"}, "agent_id"),
        ({"outcome": "reached"}, "no field"),
    ],
)
def test_bad_inspection_report(overrides: dict[str, object], match: str) -> None:
    """Unsorted or repeated seen ids, odd or NaN paths, negative distances are FieldErrors."""
    with pytest.raises(FieldError, match=match):
        codec.decode(_inspection_payload(**overrides), InspectionReport)


def test_inspection_report_is_not_an_exploration_report() -> None:
    """An inspection report decoded where an exploration Report is expected is refused."""
    with pytest.raises(UnknownMessageError, match="expected a Report"):
        codec.decode(codec.encode(_inspection_report()), Report)
