"""Replay: every recorded message on its key, in order, paced, and nothing from a bad file."""

from __future__ import annotations

import threading
from collections import defaultdict
from pathlib import Path

import pytest

from protocol.bus import Bus
from protocol.bus_config import BusConfig
from protocol.polling import wait_until
from protocol.port import Inbox, QosClass
from recording import RecordingError, read_recording, replay, retarget
from tests.recording.helpers import FakePublisher, record, short_run


class _FakeBus:
    def __init__(self) -> None:
        self.sent: list[tuple[str, bytes]] = []
        self.qos: dict[str, QosClass] = {}

    def publisher(self, key: str, qos: QosClass) -> FakePublisher:
        self.qos[key] = qos
        return FakePublisher(key, self.sent)


class _Clock(threading.Event):
    """A stop event whose waits advance a fake clock instead of sleeping."""

    def __init__(self) -> None:
        super().__init__()
        self.now = 0.0
        self.waits: list[float] = []

    def wait(self, timeout: float | None = None) -> bool:
        if timeout is not None:
            self.waits.append(timeout)
            self.now += timeout
        return False

    def time(self) -> float:
        return self.now


def test_replay_waits_the_recorded_gaps_divided_by_speed(tmp_path: Path) -> None:
    """At speed 4 the 1 ms gaps become 0.25 ms waits, and every message goes out in order."""
    messages = short_run()
    record(tmp_path / "run.mcap", messages)
    bus, clock = _FakeBus(), _Clock()
    result = replay(
        bus, read_recording(tmp_path / "run.mcap"), speed=4.0, stop=clock, clock=clock.time
    )
    assert bus.sent == messages
    assert sum(clock.waits) == pytest.approx((len(messages) - 1) * 1e-3 / 4)
    assert result.published == len(messages) and not result.stopped
    assert bus.qos["tandem/f/agent/ugv1/pose"] == "bulk"  # reliable: a replay drops nothing
    assert bus.qos["tandem/f/agent/ugv1/map"] == "map"
    assert bus.qos["tandem/f/coord/status"] == "control"


def test_replay_at_infinite_speed_does_not_wait(tmp_path: Path) -> None:
    """speed=inf publishes back to back."""
    record(tmp_path / "run.mcap", short_run())
    bus, clock = _FakeBus(), _Clock()
    replay(bus, read_recording(tmp_path / "run.mcap"), speed=float("inf"), stop=clock)
    assert clock.waits == [] and len(bus.sent) == len(short_run())


@pytest.mark.parametrize("speed", [0.0, -1.0, float("nan")])
def test_a_bad_speed_is_refused(tmp_path: Path, speed: float) -> None:
    """Speed must be > 0."""
    record(tmp_path / "run.mcap", short_run())
    with pytest.raises(RecordingError, match="speed must be > 0"):
        replay(_FakeBus(), read_recording(tmp_path / "run.mcap"), speed=speed)


def test_retarget_moves_keys_to_another_fleet_and_resyncs_to_the_map_key() -> None:
    """A resync snapshot is replayed on its map key; --fleet replaces the fleet chunk."""
    assert retarget("tandem/f/agent/a/map/resync", None) == "tandem/f/agent/a/map"
    assert retarget("tandem/f/agent/a/pose", "g") == "tandem/g/agent/a/pose"
    with pytest.raises(RecordingError):
        retarget("other/f/x", "g")


def test_replay_over_the_bus_delivers_every_message_per_key_in_order(
    endpoint: str, tmp_path: Path
) -> None:
    """A subscriber on the fleet receives each key's messages in recorded order."""
    messages = short_run("f")
    record(tmp_path / "run.mcap", messages)
    inbox = Inbox()
    with (
        Bus(BusConfig(mode="router", listen=(endpoint,), shared_memory=False)),
        Bus(BusConfig(mode="client", connect=(endpoint,), shared_memory=False)) as sub_bus,
        Bus(BusConfig(mode="client", connect=(endpoint,), shared_memory=False)) as pub_bus,
    ):
        sub_bus.subscribe("tandem/again/**", inbox, "s")
        result = replay(
            pub_bus,
            read_recording(tmp_path / "run.mcap"),
            speed=float("inf"),
            fleet="again",
            wait_s=10,
        )
        assert result.matched
        got: list[tuple[str, bytes]] = []

        def all_in() -> bool:
            got.extend((e.key, e.payload) for e in inbox.drain())
            return len(got) >= len(messages)

        assert wait_until(all_in, 10)
    per_key: dict[str, list[bytes]] = defaultdict(list)
    for key, payload in messages:
        per_key[key.replace("tandem/f/", "tandem/again/")].append(payload)
    received: dict[str, list[bytes]] = defaultdict(list)
    for key, payload in got:
        received[key].append(payload)
    assert received == per_key
