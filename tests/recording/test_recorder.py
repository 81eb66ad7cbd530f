"""The recorder's MCAP file: raw messages by key, derived channels in Foxglove schemas."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import foxglove
import numpy as np
import pytest
from mcap.reader import make_reader

from protocol.grid import FREE, OCCUPIED, UNKNOWN
from recording import (
    FleetView,
    Recorder,
    RecordingError,
    agent_color,
    final_maps,
    read_recording,
    recording_summary,
)
from recording.scene import frontier_cells
from tests.recording.helpers import GEOMETRY, delta, record, short_run


def test_the_mcap_reader_sees_every_message_once_with_its_key_and_time(tmp_path: Path) -> None:
    """The mcap package reads back each raw payload exactly once, on its key, at its time."""
    messages = short_run()
    record(tmp_path / "run.mcap", messages)
    seen: list[tuple[str, bytes, int]] = []
    with (tmp_path / "run.mcap").open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.metadata.get("tandem") == "bus":
                assert channel.message_encoding == "msgpack"
                assert schema is not None and schema.name == "tandem.bus"
                seen.append((channel.topic, message.data, message.log_time))
    expected = [(k, p, 1_000_000_000 + i * 1_000_000) for i, (k, p) in enumerate(messages)]
    assert sorted(seen) == sorted(expected)


def test_channel_counts_and_schemas_match_what_was_published(tmp_path: Path) -> None:
    """Per-key counts equal what was taken; derived channels carry Foxglove schemas."""
    messages = short_run()
    record(tmp_path / "run.mcap", messages)
    recording = read_recording(tmp_path / "run.mcap")
    counts = recording.counts()
    for key, n in Counter(k for k, _ in messages).items():
        assert counts[key] == n
    schemas = {c.topic: c.schema_name for c in recording.channels}
    assert schemas["/map/floor"] == "foxglove.Grid"
    assert schemas["/scene/agents"] == "foxglove.SceneUpdate"
    assert schemas["/scene/paths"] == "foxglove.SceneUpdate"
    assert schemas["/scene/assignments"] == "foxglove.SceneUpdate"
    assert schemas["/scene/frontiers"] == "foxglove.SceneUpdate"
    assert schemas["/agents/ugv1/pose"] == "foxglove.PoseInFrame"
    assert counts["/agents/ugv1/pose"] == 3 + 1  # three poses and the report's end pose
    assert counts["/scene/paths"] == 2  # one driven path per report
    assert [m.key for m in recording.messages] == [k for k, _ in messages]


def test_the_merged_map_is_the_join_of_every_delta(tmp_path: Path) -> None:
    """The recording's final map holds each agent's cells, occupied over free."""
    record(tmp_path / "run.mcap", short_run())
    (geometry, cells), *_ = final_maps(read_recording(tmp_path / "run.mcap")).values()
    expected = np.full(GEOMETRY.size, UNKNOWN, dtype=np.int8)
    expected[[0, 1, 40, 41]] = FREE
    expected[[20, 21]] = OCCUPIED
    assert geometry == GEOMETRY
    np.testing.assert_array_equal(cells.reshape(-1), expected)


def test_summary_recomputes_distances_and_iterations(tmp_path: Path) -> None:
    """The summary of a recording sums the agents' last total distances."""
    record(tmp_path / "run.mcap", short_run())
    summary = recording_summary(read_recording(tmp_path / "run.mcap"))
    assert summary["total_distance_m"] == pytest.approx(3.0)
    assert summary["iterations"] == 1
    assert summary["coordinator_done"] is True
    assert summary["known_cells"] == {"floor": 6}
    assert summary["rejected_messages"] == {}


def test_a_bad_payload_is_recorded_and_counted_not_raised(tmp_path: Path) -> None:
    """Garbage on the bus is kept verbatim in the file and counted by the view."""
    with Recorder(tmp_path / "run.mcap") as recorder:
        recorder.take("tandem/f/agent/ugv1/pose", b"\xc1 not msgpack", 5)
        assert recorder.view.rejected == Counter({"DecodeError": 1})
    (only,) = read_recording(tmp_path / "run.mcap").messages
    assert only.payload == b"\xc1 not msgpack"


def test_a_located_vehicles_statuses_are_recorded_but_not_decoded(tmp_path: Path) -> None:
    """Statuses only place an unseen vehicle: after its pose they are kept raw, unread."""
    bad = b"\xc1 not msgpack"
    messages = [
        ("tandem/f/agent/ugv1/status", bad),
        ("tandem/f/agent/ugv1/pose", short_run()[1][1]),
        ("tandem/f/agent/ugv1/status", bad),
    ]
    with Recorder(tmp_path / "run.mcap") as recorder:
        for t, (key, payload) in enumerate(messages):
            recorder.take(key, payload, t)
        assert recorder.view.rejected == Counter({"DecodeError": 1})
    kept = [(m.key, m.payload) for m in read_recording(tmp_path / "run.mcap").messages]
    assert kept == messages


def test_an_existing_file_is_refused(tmp_path: Path) -> None:
    """A recorder never overwrites a file unless told to."""
    (tmp_path / "run.mcap").write_bytes(b"keep me")
    with pytest.raises(RecordingError, match="exists"):
        Recorder(tmp_path / "run.mcap")
    assert (tmp_path / "run.mcap").read_bytes() == b"keep me"


def test_a_recorder_needs_a_file_or_the_live_view() -> None:
    """With neither a file nor a live view there is nothing to record to."""
    with pytest.raises(RecordingError, match="file to record to"):
        Recorder(None)


def test_a_gap_in_an_agents_deltas_is_reported_once() -> None:
    """A delta after unseen predecessors asks for the sender's snapshot, once per epoch."""
    asked: list[tuple[str, str]] = []
    view = FleetView(foxglove.Context(), on_gap=lambda fleet, agent: asked.append((fleet, agent)))
    from protocol import codec

    for seq in (2, 3):
        view.take("tandem/f/agent/ugv1/map", codec.encode(delta("ugv1", seq, {seq: 0})), seq)
    assert asked == [("f", "ugv1")]
    snapshot = delta("ugv1", 3, {0: 0, 1: 0, 2: 0, 3: 0}, snapshot=True)
    view.take("tandem/f/agent/ugv1/map/resync", codec.encode(snapshot), 9)
    cells = view.cells()
    assert cells is not None
    assert int((cells != UNKNOWN).sum()) == 4


def test_frontier_cells_match_a_cell_by_cell_check() -> None:
    """Frontier cells are exactly the free cells with an unknown 4-neighbour."""
    rng = np.random.default_rng(3)
    cells = rng.choice(np.array([UNKNOWN, FREE, OCCUPIED], dtype=np.int8), size=(9, 13))
    expected = set()
    h, w = cells.shape
    for iy in range(h):
        for ix in range(w):
            if cells[iy, ix] != FREE:
                continue
            around = [(iy + 1, ix), (iy - 1, ix), (iy, ix + 1), (iy, ix - 1)]
            if any(0 <= y < h and 0 <= x < w and cells[y, x] == UNKNOWN for y, x in around):
                expected.add((iy, ix))
    assert {(int(a), int(b)) for a, b in frontier_cells(cells)} == expected


def test_agent_colours_depend_on_the_id_alone() -> None:
    """ugv1 and ugv11 share the first colour; ugv1..ugv10 are all different."""
    assert agent_color("ugv1") == agent_color("ugv11") == agent_color("mav1")
    assert len({agent_color(f"ugv{i}") for i in range(1, 11)}) == 10
    assert agent_color("scout") == agent_color("scout")
