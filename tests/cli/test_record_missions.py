"""``tandem-sim inspect --record`` and ``tandem-sim track --record``: the files, read back
with the ``mcap`` reader."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from mcap.reader import make_reader

from cli.sim import main as sim_main

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "watchman"


def _channels(path: Path) -> tuple[Counter[str], dict[str, str]]:
    """Messages per topic and each topic's schema name, read with the mcap package."""
    counts: Counter[str] = Counter()
    schemas: dict[str, str] = {}
    with path.open("rb") as stream:
        reader = make_reader(stream)
        for schema, channel, _ in reader.iter_messages():
            counts[channel.topic] += 1
            schemas[channel.topic] = "" if schema is None else schema.name
    return counts, schemas


def test_inspect_records_routes_viewpoints_and_targets(tmp_path: Path) -> None:
    """One route per robot on the bus and as a tour, the reported paths, and the problem's
    points, in the file."""
    out = tmp_path / "inspect.mcap"
    argv = ["inspect", str(EXAMPLES / "room.yaml"), "--robots", "2", "--time-limit", "2"]
    assert sim_main([*argv, "--out", str(tmp_path), "--record", str(out)]) == 0
    counts, schemas = _channels(out)
    route_keys = [t for t in counts if t.startswith("tandem/") and t.endswith("/route")]
    assert len(route_keys) == 2 and all(counts[k] == 1 for k in route_keys)
    assert counts["/scene/routes"] == 2
    assert counts["/scene/targets"] == 1 and counts["/scene/viewpoints"] == 1
    assert sum(n for t, n in counts.items() if t.endswith("/inspection-report")) >= 2
    assert counts["/scene/paths"] >= 2
    for topic in ("/scene/routes", "/scene/targets", "/scene/viewpoints"):
        assert schemas[topic] == "foxglove.SceneUpdate"


def test_track_records_targets_and_fields_of_view_every_step(tmp_path: Path) -> None:
    """Four steps: four target updates, four footprint updates, a pose per MAV per step."""
    out = tmp_path / "track.mcap"
    argv = ["track", "--robots", "3", "--targets", "8", "--steps", "4", "--area-m", "40"]
    code = sim_main(
        [*argv, "--algorithm", "greedy", "--out", str(tmp_path / "t"), "--record", str(out)]
    )
    assert code == 0
    counts, schemas = _channels(out)
    assert counts["/scene/targets"] == 4 and counts["/scene/fov"] == 4
    assert {t: counts[t] for t in counts if t.startswith("/agents/")} == {
        f"/agents/mav{i}/pose": 4 for i in (1, 2, 3)
    }
    assert schemas["/scene/fov"] == "foxglove.SceneUpdate"
    assert schemas["/agents/mav1/pose"] == "foxglove.PoseInFrame"


def test_track_refuses_an_existing_record_file_before_running(tmp_path: Path) -> None:
    """An existing --record file is kept, exit 2, no outputs written."""
    out = tmp_path / "track.mcap"
    out.write_text("keep")
    argv = ["track", "--steps", "2", "--out", str(tmp_path / "t"), "--record", str(out)]
    assert sim_main(argv) == 2
    assert out.read_text() == "keep" and not (tmp_path / "t" / "summary.json").exists()
