"""A UGV hosting its team's coordinator while the centre is out of reach (issue 11)."""

from __future__ import annotations

import select
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agents.stand_in import StandInHost
from protocol import codec
from protocol.errors import ProtocolError
from protocol.messages import Assignment, PlannerSettings, Report
from tests.agents.test_explorer import _coord_delta, _wired
from tests.protocol.fake_port import FakePort

#: A stand-in that ends when its pipe closes, as the coordinator's --stand-in-for does.
UNTIL_EOF = [sys.executable, "-c", "import sys; sys.stdin.read()"]


class _Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _host(clock: _Clock, agent_id: str = "ugv3") -> StandInHost:
    return StandInHost(agent_id, fleet="f", after_s=5.0, command=UNTIL_EOF, clock=clock)


def test_the_lowest_standby_id_is_elected() -> None:
    """Natural order: ugv3 is elected over ugv10, not over ugv2; alone it is elected."""
    host = _host(_Clock())
    assert host.elected()
    host.standby.join("ugv10", "z10")
    assert host.elected()
    host.standby.join("ugv2", "z2")
    assert not host.elected()


def test_a_bad_delay_is_refused() -> None:
    """A stand-in delay that is not a positive number is an error, not a silent never."""
    with pytest.raises(ValueError, match="> 0"):
        StandInHost("ugv1", fleet="f", after_s=float("nan"), command=UNTIL_EOF, clock=_Clock())


def test_a_stand_in_starts_only_after_the_delay_and_ends_with_its_pipe() -> None:
    """Not while the centre is here or was never seen, not before the delay, not when a
    lower id is reachable; then one process, which ends when the host closes its pipe."""
    clock = _Clock()
    host = _host(clock)
    host.tick(centre_present=False, centre_seen=False)
    host.tick(centre_present=True, centre_seen=True)
    host.tick(centre_present=False, centre_seen=True)  # lost at t = 0
    clock.now = 4.0
    host.tick(centre_present=False, centre_seen=True)
    assert not host.running and host.started == 0
    host.standby.join("ugv1", "z1")
    clock.now = 6.0
    host.tick(centre_present=False, centre_seen=True)
    assert not host.running
    host.standby.leave("ugv1", "z1")
    host.tick(centre_present=False, centre_seen=True)
    host.tick(centre_present=False, centre_seen=True)
    try:
        assert host.running and host.started == 1
    finally:
        host.close()
    assert not host.running


def test_the_centre_back_resets_the_delay() -> None:
    """A centre that comes back before the delay, and goes again, starts the delay again."""
    clock = _Clock()
    host = _host(clock)
    host.tick(centre_present=False, centre_seen=True)
    clock.now = 4.0
    host.tick(centre_present=True, centre_seen=True)
    host.tick(centre_present=False, centre_seen=True)
    clock.now = 8.0
    host.tick(centre_present=False, centre_seen=True)
    assert host.started == 0


def test_a_stand_in_that_ended_is_reaped_and_can_start_again() -> None:
    """A stand-in that ended by itself (it handed back, or failed) is reaped; another starts
    only after the delay again, so one that fails at once is not restarted every turn."""
    clock = _Clock()
    host = StandInHost(
        "ugv1", fleet="f", after_s=1.0, command=[sys.executable, "-c", "pass"], clock=clock
    )
    host.tick(centre_present=False, centre_seen=True)
    clock.now = 2.0
    host.tick(centre_present=False, centre_seen=True)
    assert host.started == 1
    host._process.wait(30)  # type: ignore[union-attr]
    host.tick(centre_present=False, centre_seen=True)
    host.tick(centre_present=False, centre_seen=True)
    assert host.started == 1 and not host.running
    clock.now = 3.5
    host.tick(centre_present=False, centre_seen=True)
    assert host.started == 2
    host.close()


# -- planning as the centre does ------------------------------------------------------------


@pytest.mark.parametrize("run_over", [True, False])
def test_a_stand_in_that_ended_the_run_may_write_its_results(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, run_over: bool
) -> None:
    """When the run is over, the stand-in gets FINISH_WAIT_S to end, not CLOSE_WAIT_S: by
    hand on a 1.7 M-cell map it was killed at 3 s while drawing map.png. A hand-back (the
    run goes on) still kills a lingering stand-in after CLOSE_WAIT_S."""
    monkeypatch.setattr("agents.stand_in.CLOSE_WAIT_S", 0.2)
    written = tmp_path / "map.png"
    slow_writer = [
        sys.executable,
        "-c",
        f"import sys, time; sys.stdin.read(); time.sleep(1.0); open({str(written)!r}, 'w')",
    ]
    clock = _Clock()
    host = StandInHost("ugv1", fleet="f", after_s=1.0, command=slow_writer, clock=clock)
    host.tick(centre_present=False, centre_seen=True)
    clock.now = 2.0
    host.tick(centre_present=False, centre_seen=True)
    assert host.running
    host.close(run_over=run_over)
    assert not host.running
    assert written.exists() == run_over


def _settings(issuer: str = "coord", allocator: str = "incremental") -> bytes:
    toml = 'max_iterations = 40\n[teams]\nmode = "auto"\n'
    return codec.encode(PlannerSettings(issuer=issuer, allocator=allocator, config_toml=toml))


def test_the_stand_in_gets_the_centres_allocator_and_config() -> None:
    """The centre's answer is kept (a stand-in's is not) and its command line carries the
    centre's allocator and a --config file of its settings."""
    host = _host(_Clock())
    assert host.stand_in_command() == UNTIL_EOF
    host.take_settings("f/coord/settings", _settings())
    host.take_settings("f/coord/settings", _settings(issuer="ugv1", allocator="nearest"))
    command = host.stand_in_command()
    try:
        assert command[: len(UNTIL_EOF)] == UNTIL_EOF
        assert command[len(UNTIL_EOF) : -1] == ["--allocator", "incremental", "--config"]
        assert Path(command[-1]).read_text(encoding="utf-8").startswith("max_iterations = 40")
    finally:
        host.close()
    assert not Path(command[-1]).exists()  # the file goes with the host


def test_each_stand_in_writes_its_outputs_in_its_own_folder(tmp_path: Path) -> None:
    """With an output folder, the next stand-in's command writes under stand-in-N."""
    host = StandInHost(
        "ugv3", fleet="f", after_s=5.0, command=UNTIL_EOF, clock=_Clock(), out_dir=tmp_path
    )
    out = tmp_path / "stand-in-1"
    assert host.stand_in_command()[len(UNTIL_EOF) :] == [
        "--out", str(out), "--result", str(out / "result.npz"),
    ]  # fmt: skip
    host.started = 1
    assert str(tmp_path / "stand-in-2") in host.stand_in_command()
    host.close()


def test_a_malformed_settings_answer_is_rejected() -> None:
    """Bad TOML in the answer raises a ProtocolError (the loop counts it) and keeps none."""
    host = _host(_Clock())
    bad = codec.encode(PlannerSettings(issuer="coord", allocator="ip", config_toml="x = 1"))
    bad = bad.replace(b"x = 1", b"x = =")
    with pytest.raises(ProtocolError, match="TOML"):
        host.take_settings("f/coord/settings", bad)
    assert host.settings is None
    host.close()


def test_the_settings_are_asked_when_the_centre_appears() -> None:
    """Each time the centre's token appears the host asks it how it plans, once."""
    port = FakePort()
    agent = _wired(port)
    host = _host(_Clock())
    host.watch(agent.loop, port)
    for present in (True, True, False, True):
        host.tick(centre_present=present, centre_seen=True)
        deadline = time.monotonic() + 10.0
        while agent.loop.asking() and time.monotonic() < deadline:
            time.sleep(0.01)  # the query runs on its own thread
    asked = [key for key in port.queries if key.endswith("/coord/settings")]
    assert len(asked) == 2
    host.close()


def test_a_stand_in_failing_with_the_centres_settings_falls_back_to_the_defaults() -> None:
    """A stand-in that exits with an error under the centre's settings (an allocator this
    install lacks, say) is followed by one with the defaults, not the same failure again."""
    clock = _Clock()
    failing = [sys.executable, "-c", "raise SystemExit(2)"]
    host = StandInHost("ugv1", fleet="f", after_s=1.0, command=failing, clock=clock)
    host.take_settings("f/coord/settings", _settings())
    host.tick(centre_present=False, centre_seen=True)
    clock.now = 2.0
    host.tick(centre_present=False, centre_seen=True)
    assert host.started == 1
    host._process.wait(30)  # type: ignore[union-attr]
    host.tick(centre_present=False, centre_seen=True)
    assert host.settings is None and host.stand_in_command() == failing
    host.close()


# -- the agent with two coordinators -------------------------------------------------------


def test_a_stand_in_going_while_the_centre_is_here_is_no_loss() -> None:
    """The stand-in's token goes (it handed back) with the centre's present: the agent is not
    "lost", keeps an order of the centre, and drops one of the stand-in."""
    port = FakePort()
    agent = _wired(port)
    agent.loop.presence.join("coord", "zc")
    agent._pending = Assignment(iteration=3, agent_id="u1", has_goal=False, issuer="coord", epoch=2)
    agent._coordinator_left("ugv1")
    assert agent._coord_lost_at is None and agent._pending is not None
    agent._pending = Assignment(iteration=7, agent_id="u1", has_goal=False, issuer="ugv1", epoch=1)
    agent._coordinator_left("ugv1")
    assert agent._pending is None


def test_a_map_on_the_coordinators_key_needs_a_coordinator_behind_it() -> None:
    """A stand-in broadcasts under its host's id: taken while that id's coordinator token is
    here, rejected (and counted) otherwise."""
    delta = _coord_delta(snapshot=True, epoch=5, sender="ugv1")
    port = FakePort()
    agent = _wired(port)
    port.deliver("tandem/f/coord/map", codec.encode(delta))
    agent.loop.drain()
    assert sum(agent.loop.rejected.values()) == 1
    agent.loop.presence.join("ugv1", "zs")
    port.deliver("tandem/f/coord/map", codec.encode(delta))
    agent.loop.drain()
    assert agent._coord_seq("ugv1") == 0 and sum(agent.loop.rejected.values()) == 1


def test_an_iteration_number_of_another_planner_is_a_new_order() -> None:
    """The centre's iteration 2 after the stand-in's iteration 2 is driven (another epoch),
    not answered as a copy."""
    port = FakePort()
    agent = _wired(port)
    for epoch in (1, 2):
        order = Assignment(iteration=2, agent_id="u1", has_goal=False, issuer="coord", epoch=epoch)
        port.deliver("tandem/f/agent/u1/assign", codec.encode(order))
        agent.loop.drain()
        agent._tick()
    assert agent.stats.iterations == 2
    assert [r.iteration for r in port.sent("/report", Report)] == [2, 2]


def test_a_killed_host_ends_its_stand_in() -> None:
    """A host killed -9 cannot close anything: the stand-in StandInHost started still sees
    end-of-file on its pipe (the kernel closes the host's end) and ends."""
    child = "import sys; sys.stdin.read(); print('eof', flush=True)"
    host = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time\n"
            "from agents.stand_in import StandInHost\n"
            f"host = StandInHost('ugv1', fleet='f', after_s=0.01, command=[sys.executable, "
            f"'-c', {child!r}], clock=time.monotonic)\n"
            "host.tick(centre_present=False, centre_seen=True)\n"
            "time.sleep(0.05)\n"
            "host.tick(centre_present=False, centre_seen=True)\n"
            "print('started' if host.running else 'not started', flush=True)\n"
            "time.sleep(60)\n",
        ],
        stdin=subprocess.PIPE,  # held open here: a stand-in that read the host's stdin
        stdout=subprocess.PIPE,  # would never see end-of-file
        text=True,
    )
    assert host.stdout is not None
    try:
        assert host.stdout.readline().strip() == "started"
        host.kill()
        host.wait()
        ready, _, _ = select.select([host.stdout], [], [], 20.0)
        assert ready, "the stand-in did not end when its host was killed"
        assert host.stdout.readline().strip() == "eof"  # the stand-in's own line, then it ends
    finally:
        if host.poll() is None:
            host.kill()
            host.wait()
