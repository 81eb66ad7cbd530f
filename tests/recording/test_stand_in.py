"""Stand-ins: the recorded agents' tokens and resync answers, on a replay's session."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from protocol import codec
from protocol.messages import AgentStatus, MapDelta
from protocol.port import Envelope, Inbox, QosClass
from recording import StandIns, read_recording, replay
from tests.recording.helpers import FakePublisher, delta, record, short_run

ZID = "a1b2c3"


class _Query:
    def __init__(self) -> None:
        self.replies: list[bytes] = []
        self.closed = False

    @property
    def key(self) -> str:
        return "tandem/z/agent/ugv1/map/resync"

    @property
    def payload(self) -> bytes:
        return b""

    def reply(self, payload: bytes) -> None:
        self.replies.append(payload)

    def close(self) -> None:
        self.closed = True


class _Bus:
    """Publishers that record puts; a query is pushed to ugv1's resync key after ``ask_after``
    puts."""

    def __init__(self, ask_after: int = -1) -> None:
        self.sent: list[tuple[str, bytes]] = []
        self.tokens: list[str] = []
        self.served: dict[str, tuple[Inbox, str]] = {}
        self.ask_after = ask_after
        self.query = _Query()

    def publisher(self, key: str, qos: QosClass) -> FakePublisher:
        bus = self

        class _Asking(FakePublisher):
            def put(self, payload: bytes) -> None:
                super().put(payload)
                if len(bus.sent) == bus.ask_after:
                    inbox, tag = bus.served["tandem/z/agent/ugv1/map/resync"]
                    inbox.push(Envelope(tag, "query", bus.query.key, query=bus.query))

        return _Asking(key, self.sent)

    def declare_token(self, key: str) -> None:
        self.tokens.append(key)

    def serve(self, key_expr: str, inbox: Inbox, tag: str) -> None:
        self.served[key_expr] = (inbox, tag)


def _with_statuses(fleet: str = "f") -> list[tuple[str, bytes]]:
    out = []
    for agent in ("ugv1", "ugv2"):
        status = AgentStatus(
            agent_id=agent,
            kind="ugv",
            state="ready",
            epoch=1,
            stamp_s=0.0,
            x_m=0.0,
            y_m=0.0,
            zid=ZID if agent == "ugv1" else "d4e5f6",
        )
        out.append((f"tandem/{fleet}/agent/{agent}/status", codec.encode(status)))
    return out + short_run(fleet)


def test_stand_ins_hold_every_recorded_agents_token_on_the_replay_fleet(tmp_path: Path) -> None:
    """One token per recorded (agent, session), on the fleet replayed to."""
    record(tmp_path / "run.mcap", _with_statuses())
    bus = _Bus()
    StandIns(bus, read_recording(tmp_path / "run.mcap"), fleet="z")
    assert sorted(bus.tokens) == [
        "tandem/z/alive/agent/ugv1/a1b2c3",
        "tandem/z/alive/agent/ugv2/d4e5f6",
    ]


def test_agents_only_leaves_the_coordinators_messages_out(tmp_path: Path) -> None:
    """With agents_only, nothing is put on a coordinator key."""
    record(tmp_path / "run.mcap", _with_statuses())
    bus = _Bus()
    result = replay(
        bus, read_recording(tmp_path / "run.mcap"), speed=float("inf"), agents_only=True
    )
    assert result.published == len(_with_statuses()) - 1
    assert all("/agent/" in key for key, _ in bus.sent)


def test_a_resync_query_gets_the_snapshot_of_what_was_replayed_so_far(tmp_path: Path) -> None:
    """Asked after ugv1's first delta, the stand-in answers that delta's cells at its seq."""
    messages = _with_statuses()
    record(tmp_path / "run.mcap", messages)
    first = next(i for i, (k, _) in enumerate(messages) if k == "tandem/f/agent/ugv1/map")
    bus = _Bus(ask_after=first + 1)
    recording = read_recording(tmp_path / "run.mcap")
    stand_ins = StandIns(bus, recording, fleet="z")
    replay(bus, recording, speed=float("inf"), fleet="z", stand_ins=stand_ins)
    assert bus.query.closed and len(bus.query.replies) == 1
    snapshot = codec.decode(bus.query.replies[0], MapDelta)
    expected = delta("ugv1", 0, {0: 0, 20: 100})
    assert snapshot.snapshot and (snapshot.agent_id, snapshot.epoch, snapshot.seq) == ("ugv1", 1, 0)
    np.testing.assert_array_equal(snapshot.indices, expected.indices)
    np.testing.assert_array_equal(snapshot.values, expected.values)
