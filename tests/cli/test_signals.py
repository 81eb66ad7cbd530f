"""Signals as a user sends them: Ctrl-C and SIGTERM to commands that run or wait."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.cli.test_commands import _env
from tests.sims.small_world import write_two_rooms

#: A run of many short iterations (short drives, a short laser), so it is still running when
#: the signal comes however fast the machine is (nav2_depot with 1 UGV takes about 2.5 s).
_SLOW = ("--horizon-m", "0.3", "--laser-range-m", "2")


def test_sigint_ends_explore_with_a_partial_summary(tmp_path: Path) -> None:
    """SIGINT during an in-process run: exit 130, summary.json says stopped: signal."""
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            *(sys.executable, "-m", "cli.sim", "-v", "explore", "--world", "nav2_depot"),
            *("--ugv", "1", "--max-iterations", "100000", "--out", str(out), "--no-progress"),
            *_SLOW,
        ],
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    # The coordinator is up (imports can take long on a loaded machine); then let it iterate.
    seen = _await_line(proc, b"to join", timeout_s=180.0)
    time.sleep(10.0)
    assert proc.poll() is None, "the run ended before the signal could test anything"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    err = seen + err
    summary = json.loads((out / "summary.json").read_text())
    assert proc.returncode == 130, err.decode()
    assert summary["completed"] is False and summary["stopped"] == "signal"
    assert (out / "map.png").is_file()
    assert b"Traceback" not in err


def _await_line(proc: subprocess.Popen[bytes], marker: bytes, *, timeout_s: float) -> bytes:
    """Read the process's stderr until a line holding ``marker`` (what it printed so far)."""
    import selectors

    assert proc.stderr is not None
    seen = b""
    deadline = time.monotonic() + timeout_s
    with selectors.DefaultSelector() as selector:
        selector.register(proc.stderr, selectors.EVENT_READ)
        while marker not in seen:
            left = deadline - time.monotonic()
            assert left > 0, f"no {marker!r} on stderr within {timeout_s} s: {seen!r}"
            if selector.select(left):
                chunk = os.read(proc.stderr.fileno(), 4096)
                assert chunk, f"stderr closed before {marker!r}: {seen!r}"
                seen += chunk
    return seen


def _children(pid: int) -> list[int]:
    """Linux: the child processes of ``pid``."""
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(c) for c in path.read_text().split()] if path.exists() else []


@pytest.mark.parametrize("delay_s", [0.0, 6.0])
def test_sigterm_to_a_process_fleet_ends_every_process(tmp_path: Path, delay_s: float) -> None:
    """SIGTERM to explore --processes, early (joining) or mid-run: exit 143, no traceback,
    no surviving process, no temporary folder left, and a partial summary (whose agents
    were each sent the signal) whenever the coordinator had one."""
    out, scratch = tmp_path / "out", tmp_path / "tmp"
    scratch.mkdir()
    proc = subprocess.Popen(
        [
            *(sys.executable, "-m", "cli.sim", "explore", "--world", "nav2_depot", "--ugv", "2"),
            *("--processes", "--max-iterations", "100000", "--out", str(out), "--no-progress"),
            *_SLOW,
        ],
        env={**_env(), "TMPDIR": str(scratch)},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    deadline = time.monotonic() + 60.0
    while len(_children(proc.pid)) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)  # the launcher has spawned its coordinator and agents
    time.sleep(delay_s)
    assert proc.poll() is None, "the run ended before the signal could test anything"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err.decode()
    assert b"Traceback" not in err
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("processes of the fleet survived SIGTERM")
    assert list(scratch.iterdir()) == []
    if (out / "summary.json").exists():
        assert json.loads((out / "summary.json").read_text())["stopped"] == "signal"
        # The launcher sent SIGTERM to each agent itself (they did not wait for the
        # coordinator's "done" or a lost-coordinator timeout to end them).
        assert err.count(b"stopped by SIGTERM after") == 2, err.decode()
    else:
        assert b"nothing to write" in err


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_client_waiting_for_its_router_stops_on_a_signal(signum: int, code: int) -> None:
    """tandem-router -m client with no router there says it waits, and stops on a signal."""
    from sims.endpoints import free_loopback_endpoint

    proc = subprocess.Popen(
        [sys.executable, "-m", "cli.router", "-m", "client", "-e", free_loopback_endpoint()],
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stderr is not None
    line = proc.stderr.readline()  # the "waiting" line: the client is inside its wait
    assert b"waiting for a router" in line
    sent = time.monotonic()
    proc.send_signal(signum)
    proc.communicate(timeout=10)
    assert proc.returncode == code
    assert time.monotonic() - sent < 2.0


@pytest.mark.parametrize("command", ["coordinator", "agent"])
def test_a_process_waiting_for_its_fleet_stops_on_sigint(command: str, tmp_path: Path) -> None:
    """A coordinator waiting for agents, or an agent waiting for its router, exits 130
    within two seconds of Ctrl-C."""
    from sims.endpoints import free_loopback_endpoint

    world = str(write_two_rooms(tmp_path))
    endpoint = free_loopback_endpoint()
    argv = {
        "coordinator": ["--world", world, "--expect", "2", "-l", endpoint],
        "agent": ["--id", "ugv1", "--world", world, "--start=1.0,1.5", "-e", endpoint],
    }[command]
    proc = subprocess.Popen(
        [sys.executable, "-m", f"cli.{command}", *argv],
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    _await_line(proc, b"waiting", timeout_s=60.0)  # imports done, signal handlers set
    assert proc.poll() is None
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=10)
    assert proc.returncode == 130, err.decode()
    assert time.monotonic() - sent < 2.0
    assert b"Traceback" not in err
