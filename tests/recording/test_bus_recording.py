"""Recording over a real Zenoh bus: every message once, gaps filled by a resync query."""

from __future__ import annotations

import threading
from collections import Counter
from pathlib import Path

import numpy as np

from protocol import codec
from protocol.bus import Bus
from protocol.bus_config import BusConfig
from protocol.grid import UNKNOWN
from protocol.polling import wait_until
from protocol.port import Inbox
from recording import BusRecorder, Recorder, final_maps, read_recording
from tests.recording.helpers import delta, short_run


def _router(endpoint: str) -> BusConfig:
    return BusConfig(mode="router", listen=(endpoint,), shared_memory=False)


def _client(endpoint: str) -> BusConfig:
    return BusConfig(mode="client", connect=(endpoint,), shared_memory=False)


def test_every_bus_message_of_a_short_run_is_recorded_exactly_once(
    endpoint: str, tmp_path: Path
) -> None:
    """Each (key, payload) published on the fleet is in the file once; other fleets are not."""
    messages = short_run("f")
    other = ("tandem/g/agent/ugv1/pose", messages[1][1])
    path = tmp_path / "run.mcap"
    with (
        Bus(_router(endpoint)),
        Bus(_client(endpoint)) as rec_bus,
        Bus(_client(endpoint)) as pub_bus,
        Recorder(path) as recorder,
        BusRecorder(rec_bus, recorder, fleet="f"),
    ):
        pubs = [pub_bus.publisher(k, "control") for k, _ in messages]
        assert pub_bus.wait_matched(pubs, 10)
        pub_bus.put(*other, "control")
        for (_, payload), pub in zip(messages, pubs, strict=True):
            pub.put(payload)
        assert wait_until(lambda: sum(recorder.counts.values()) >= len(messages), 10)
    recorded = Counter((m.key, m.payload) for m in read_recording(path).messages)
    assert recorded == Counter(messages)


def test_a_missed_start_of_an_agents_deltas_is_fetched_by_a_resync_query(
    endpoint: str, tmp_path: Path
) -> None:
    """Seeing seq 2 first, the recorder asks the agent's resync queryable and records the answer."""
    snapshot = delta("ugv1", 1, {0: 0, 1: 100, 2: 0}, snapshot=True)
    later = delta("ugv1", 2, {5: 0})
    resync_key = "tandem/f/agent/ugv1/map/resync"
    path = tmp_path / "run.mcap"
    inbox = Inbox()
    done = threading.Event()

    def answer() -> None:
        while not done.is_set():
            envelope = inbox.get(0.05)
            if envelope is not None and envelope.query is not None:
                envelope.query.reply(codec.encode(snapshot))
                envelope.query.close()

    with (
        Bus(_router(endpoint)),
        Bus(_client(endpoint)) as rec_bus,
        Bus(_client(endpoint)) as agent_bus,
        Recorder(path) as recorder,
    ):
        agent_bus.serve(resync_key, inbox, "resync")
        answering = threading.Thread(target=answer, daemon=True)
        answering.start()
        with BusRecorder(rec_bus, recorder, fleet="f"):
            pub = agent_bus.publisher("tandem/f/agent/ugv1/map", "map")
            assert agent_bus.wait_matched([pub], 10)
            pub.put(codec.encode(later))
            assert wait_until(lambda: recorder.counts[resync_key] == 1, 10)
        done.set()
        answering.join(5)
    recording = read_recording(path)
    assert [m.key for m in recording.messages] == ["tandem/f/agent/ugv1/map", resync_key]
    (_, cells), *_ = final_maps(recording).values()
    assert sorted(np.flatnonzero(cells.reshape(-1) != UNKNOWN).tolist()) == [0, 1, 2, 5]
