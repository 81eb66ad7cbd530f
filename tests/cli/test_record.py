"""tandem-record and tandem-replay from the command line."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import pytest

from cli import record as record_cli
from cli import replay as replay_cli
from protocol.bus import Bus
from protocol.bus_config import BusConfig
from protocol.polling import wait_until
from protocol.port import Inbox
from recording import read_recording
from tests.recording.helpers import record, short_run


def _router(endpoint: str) -> BusConfig:
    return BusConfig(mode="router", listen=(endpoint,), shared_memory=False)


def _client(endpoint: str) -> BusConfig:
    return BusConfig(mode="client", connect=(endpoint,), shared_memory=False)


def test_record_needs_a_file_or_the_live_view(capsys: pytest.CaptureFixture[str]) -> None:
    """Neither --out nor --live: a usage error (exit 2)."""
    with pytest.raises(SystemExit) as exit_info:
        record_cli.main(["--duration-s", "1"])
    assert exit_info.value.code == 2
    assert "give --out FILE, --live, or both" in capsys.readouterr().err


def test_record_refuses_an_existing_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An existing --out is kept and reported, exit 2."""
    out = tmp_path / "run.mcap"
    out.write_text("keep")
    assert record_cli.main(["--out", str(out), "--duration-s", "1", "-e", "tcp/127.0.0.1:1"]) == 2
    assert "exists" in capsys.readouterr().err
    assert out.read_text() == "keep"


def test_record_writes_what_a_fleet_publishes(endpoint: str, tmp_path: Path) -> None:
    """For --duration-s, every message published on the fleet lands in the file."""
    messages = short_run("f")
    out = tmp_path / "run.mcap"
    with Bus(_router(endpoint)), Bus(_client(endpoint)) as pub_bus:
        pubs = [pub_bus.publisher(k, "control") for k, _ in messages]

        def publish() -> None:
            if pub_bus.wait_matched(pubs, 10):
                for (_, payload), pub in zip(messages, pubs, strict=True):
                    pub.put(payload)

        thread = threading.Thread(target=publish, daemon=True)
        thread.start()
        code = record_cli.main(
            ["--out", str(out), "--fleet", "f", "-e", endpoint, "--duration-s", "2"]
        )
        thread.join(5)
    assert code == 0
    assert sorted((m.key, m.payload) for m in read_recording(out).messages) == sorted(messages)


def test_replay_refuses_a_truncated_file_and_publishes_nothing(
    endpoint: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A cut file: `tandem-replay: error: ... truncated`, exit 2, no message on the bus."""
    record(tmp_path / "run.mcap", short_run("f"))
    data = (tmp_path / "run.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) - 40])
    inbox = Inbox()
    with Bus(_router(endpoint)) as router:
        router.subscribe("tandem/**", inbox, "s")
        assert replay_cli.main([str(cut), "-e", endpoint, "--speed", "inf"]) == 2
        assert inbox.get(0.5) is None
    err = capsys.readouterr().err
    assert err.startswith("tandem-replay: error: ") and "cut.mcap" in err


def test_replay_info_describes_the_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--info prints counts and distances as JSON without a bus."""
    record(tmp_path / "run.mcap", short_run("f"))
    assert replay_cli.main([str(tmp_path / "run.mcap"), "--info"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["bus_messages"] == len(short_run("f"))
    assert info["topics"]["tandem/f/agent/ugv1/pose"] == 3


def test_replay_publishes_every_message(endpoint: str, tmp_path: Path) -> None:
    """tandem-replay --fleet z puts every recorded message on fleet z's keys."""
    messages = short_run("f")
    record(tmp_path / "run.mcap", messages)
    inbox = Inbox()
    with Bus(_router(endpoint)) as router:
        router.subscribe("tandem/z/**", inbox, "s")
        args = [str(tmp_path / "run.mcap"), "-e", endpoint, "--speed", "inf", "--fleet", "z"]
        assert replay_cli.main(args) == 0
        got: list[tuple[str, bytes]] = []

        def all_in() -> bool:
            got.extend((e.key, e.payload) for e in inbox.drain())
            return len(got) >= len(messages)

        assert wait_until(all_in, 10)
    assert sorted(got) == sorted((k.replace("/f/", "/z/"), p) for k, p in messages)


@pytest.mark.parametrize("speed", ["0", "-2", "fast"])
def test_replay_refuses_a_bad_speed(speed: str, capsys: pytest.CaptureFixture[str]) -> None:
    """--speed must be a number > 0 or inf."""
    with pytest.raises(SystemExit) as exit_info:
        replay_cli.main(["x.mcap", "--speed", speed])
    assert exit_info.value.code == 2
    assert "--speed" in capsys.readouterr().err


def test_sigint_ends_a_recording_with_a_complete_file(endpoint: str, tmp_path: Path) -> None:
    """Ctrl-C: exit 130, and the file reads back whole (footer, CRCs)."""
    import signal
    import subprocess
    import sys

    out = tmp_path / "run.mcap"
    with Bus(_router(endpoint)):
        proc = subprocess.Popen(
            [sys.executable, "-m", "cli.record", "--out", str(out), "--fleet", "f", "-e", endpoint],
            stderr=subprocess.PIPE,
        )
        try:
            assert wait_until(out.exists, 20)
            proc.send_signal(signal.SIGINT)
            assert proc.wait(timeout=20) == 130
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert read_recording(out).messages == ()


def test_coordinator_records_its_fleet(tmp_path: Path) -> None:
    """tandem-coordinator --record FILE: after a run with one agent the file holds the
    coordinator's and the agent's messages and the derived grid; an existing file is refused
    before anything runs."""
    import subprocess
    import sys

    from sims.endpoints import free_loopback_endpoint
    from tests.cli.test_commands import _env
    from tests.sims.small_world import write_two_rooms

    world = str(write_two_rooms(tmp_path))
    endpoint = free_loopback_endpoint()
    path = tmp_path / "coord.mcap"
    coordinator = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cli.coordinator",
            "--world",
            world,
            "-l",
            endpoint,
            "--record",
            str(path),
            "--fleet",
            "rec",
        ],
        env=_env(),
        stderr=subprocess.PIPE,
        text=True,
    )
    agent = subprocess.run(
        [
            sys.executable,
            "-m",
            "cli.agent",
            "--id",
            "ugv1",
            "--world",
            world,
            "--start=1.0,1.5",
            "-e",
            endpoint,
            "--fleet",
            "rec",
        ],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    _, err = coordinator.communicate(timeout=120)
    assert agent.returncode == 0, agent.stderr
    assert coordinator.returncode == 0, err
    counts = read_recording(path).counts()
    assert counts["tandem/rec/coord/status"] > 0 and counts["tandem/rec/agent/ugv1/map"] > 0
    assert counts["/map/floor"] > 0
    again = subprocess.run(
        [
            sys.executable,
            "-m",
            "cli.coordinator",
            "--world",
            world,
            "-l",
            endpoint,
            "--record",
            str(path),
            "--join-timeout-s",
            "1",
        ],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert again.returncode == 2 and "exists" in again.stderr


def test_replay_refuses_a_negative_linger(capsys: pytest.CaptureFixture[str]) -> None:
    """--linger-s must be >= 0: a usage error before the file is read."""
    with pytest.raises(SystemExit) as exit_info:
        replay_cli.main(["x.mcap", "--as-agents", "--linger-s", "-1"])
    assert exit_info.value.code == 2
    assert "--linger-s must be >= 0" in capsys.readouterr().err
