"""A deployed fleet whose central coordinator goes out of reach: a UGV process stands in for
it, and hands the team back when the centre returns (issue 11)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from sims.endpoints import free_loopback_endpoint
from sims.fleet_commands import agent_argv, coordinator_argv
from sims.scenario import ExploreScenario
from tests.cli.test_deploy import _as_client

WORLD = "nav2_depot"
#: The starts an in-process run of this world gives its two UGVs.
STARTS = ((23.675, 12.925), (23.075, 12.875))


class _Lines:
    """Collects a process's stderr lines on a thread (a pipe left unread would stall it)."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.lines: list[str] = []
        assert proc.stderr is not None
        stream = proc.stderr
        self._thread = threading.Thread(target=lambda: self.lines.extend(stream), daemon=True)
        self._thread.start()

    def wait_for(self, text: str, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if any(text in line for line in list(self.lines)):
                return True
            time.sleep(0.1)
        return False

    def text(self) -> str:
        return "".join(self.lines)


@pytest.mark.timeout(240)
def test_a_stand_in_keeps_the_team_exploring_and_hands_back(tmp_path: Path) -> None:
    """The centre paused past its lease: ugv1 (the lowest id) starts a stand-in, both UGVs
    take its orders and drive; the centre resumed takes the team back with a higher planner
    epoch, the stand-in ends, and the run completes with the map the team made meanwhile."""
    scenario = ExploreScenario(world=WORLD, ugvs=2, starts=STARTS)
    endpoint = free_loopback_endpoint()
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    router = subprocess.Popen([sys.executable, "-m", "cli.router", "-l", endpoint], text=True)
    procs: list[subprocess.Popen[str]] = []
    try:
        coordinator = [
            *_as_client(coordinator_argv(scenario, endpoint, tmp_path / "r.npz"), endpoint),
            *("--lease-s", "1", "--out", str(out)),
        ]
        procs.append(subprocess.Popen(coordinator, stderr=subprocess.PIPE, text=True, env=env))
        for agent, start in zip(scenario.agent_ids, scenario.starts, strict=True):
            argv = _as_client(agent_argv(scenario, agent, start, endpoint), endpoint)
            kept = ["--stand-in-out", str(tmp_path / agent)]
            procs.append(
                subprocess.Popen(
                    [*argv, "--stand-in-after", "2", "--lease-s", "1", *kept],
                    stderr=subprocess.PIPE,
                    text=True,
                    env=env,
                )
            )
        central, ugv1, ugv2 = procs
        logs = {name: _Lines(p) for name, p in zip(("coord", "ugv1", "ugv2"), procs, strict=True)}
        assert logs["ugv1"].wait_for("in team 0", 120), logs["ugv1"].text()
        central.send_signal(signal.SIGSTOP)
        try:
            assert logs["ugv1"].wait_for("starting a stand-in coordinator", 30)
            assert logs["ugv2"].wait_for("orders from ugv1", 60), logs["ugv2"].text()
            time.sleep(2.0)  # the stand-in's iterations
        finally:
            central.send_signal(signal.SIGCONT)
        assert central.wait(timeout=120) == 0, logs["coord"].text()
        assert ugv1.wait(timeout=30) == 0 and ugv2.wait(timeout=30) == 0
    finally:
        for proc in [router, *procs]:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
    for name in ("ugv1", "ugv2"):
        text = logs[name].text()
        assert "-> coord (epoch" in text, text  # the centre took it back, above the stand-in
        assert "the coordinator says the run completed" in text
    assert "handing back: the central coordinator is back" in logs["ugv1"].text()
    # The stand-in planned as the centre does (its --allocator), not with the defaults.
    assert "a stand-in would plan as the centre does: allocator nearest" in logs["ugv1"].text()
    assert "the nearest allocator" in logs["ugv1"].text()
    # What the stand-in planned is kept on its host: its own summary and map.
    stand_in = json.loads((tmp_path / "ugv1" / "stand-in-1" / "summary.json").read_text())
    assert stand_in["iterations"] >= 1 and (tmp_path / "ugv1" / "stand-in-1" / "map.png").is_file()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"]
    assert summary["coverage"]["floor"] >= 0.95  # in one process: 0.966
    driven = {a["id"]: a["distance_m"] for a in summary["agents"]}
    assert min(driven.values()) > 0.0
