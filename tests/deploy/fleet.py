"""A deployed fleet across two hosts: routers, coordinator, vehicles and observers as OS
processes in the namespaces of :mod:`tests.deploy.hosts`, with the link cut mid-run.

Host ``a`` runs a ``tandem-router``, the coordinator and the first half of the UGVs; host
``b`` runs its own ``tandem-router``, linked to ``a``'s over TCP the way a second machine's
would be (``-e tcp/<a's address>:7447``), and the other UGVs. Every process on a host is a
client of that host's router on loopback. An observer (:mod:`tests.deploy.watch`) on each
host logs what arrives there. :func:`run_two_hosts` starts it all, cuts the link once the
run is under way, restores it, waits for the end and returns what was seen
(:class:`Observation`, JSON-ready, so one run can serve several tests and processes).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Final

from tests.deploy.hosts import Host, HostPair

__all__ = ["Observation", "Processes", "Scenario", "read_lines", "run_two_hosts"]

REPO: Final = Path(__file__).resolve().parents[2]
#: Every host's router listens here (namespaces do not share ports).
ROUTER_PORT: Final = 7447
LOCAL_ROUTER: Final = f"tcp/127.0.0.1:{ROUTER_PORT}"


#: Host b's router retries its link to a every 0.25-0.5 s; Zenoh's defaults back off to 4 s,
#: and the cut-off team then came back ~8 s after the link, by when it had explored all it
#: could reach and had nothing left to drive (a field deployment would shorten them too).
ROUTER_B_RETRY: Final = {
    "connect": {
        "retry": {"period_init_ms": 250, "period_max_ms": 500, "period_increase_factor": 1.5}
    }
}


@dataclass(frozen=True, slots=True, kw_only=True)
class Scenario:
    """What runs where, and the faults on the link between the hosts."""

    world: str = "nav2_depot"
    ugvs_a: tuple[str, ...] = ("ugv1", "ugv2")
    ugvs_b: tuple[str, ...] = ("ugv3", "ugv4")
    #: Distance driven per iteration: short, so the run lasts through the outage.
    horizon_m: float = 1.0
    seed: int = 0
    #: Share of packets the nftables rule drops on the link, each way (%).
    loss_percent: int = 10
    #: The link's bandwidth each way (tc tbf).
    rate: str = "4mbit"
    #: The routers' link lease: a cut link is noticed after this, and the other host's
    #: vehicles leave the coordinator's view.
    router_lease_s: float = 2.0
    #: The outage starts once every vehicle reported this iteration...
    outage_after_iteration: int = 4
    #: ... and lasts until host a's vehicles ran this many iterations after noticing it and
    #: host b's this many under the stand-in its lowest UGV hosts (issue 11's hand-over)...
    outage_iterations: int = 12
    outage_iterations_b: int = 3
    #: ... or this long at most.
    max_outage_s: float = 45.0
    #: How long the cut-off UGVs wait for the centre before one hosts a stand-in.
    stand_in_after_s: float = 2.0
    #: Longest wait for the coordinator to end the run after the link is back.
    run_timeout_s: float = 120.0

    @property
    def ugvs(self) -> tuple[str, ...]:
        """Every vehicle, host ``a``'s first."""
        return (*self.ugvs_a, *self.ugvs_b)


@dataclass(slots=True, kw_only=True)
class Observation:
    """What one two-host run showed (times in ns of the wall clock, shared by the hosts)."""

    folder: str
    down_ns: int = 0
    #: When host a's observer had seen host b's vehicles leave.
    noticed_ns: int = 0
    up_ns: int = 0
    #: Whether the coordinator was still running when the link came back.
    running_at_up: bool = False
    exit_codes: dict[str, int | None] = field(default_factory=dict)
    #: Packets the loss rule dropped, by direction seen from host b (in: from a).
    dropped: dict[str, int] = field(default_factory=dict)
    #: Each host's token bucket (tc tbf) statistics at the end, by host name.
    bandwidth: dict[str, dict[str, int]] = field(default_factory=dict)
    started_ns: int = 0
    ended_ns: int = 0
    #: Which host each vehicle ran on.
    host_of: dict[str, str] = field(default_factory=dict)

    def to_json(self) -> str:
        """The observation as JSON (:meth:`from_json` reads it back)."""
        return json.dumps(asdict(self), indent=2)

    @classmethod
    def from_json(cls, text: str) -> Observation:
        """An observation written by :meth:`to_json`."""
        return cls(**json.loads(text))

    @property
    def path(self) -> Path:
        """The run's folder: logs, observer lines, the coordinator's outputs."""
        return Path(self.folder)

    def lines(self, host: str) -> list[dict[str, Any]]:
        """The observer lines of host ``a`` or ``b``."""
        return read_lines(self.path / f"watch-{host}.jsonl")


def read_lines(path: Path) -> list[dict[str, Any]]:
    """The JSON lines of an observer's file (a last line cut short by a kill is left out)."""
    records: list[dict[str, Any]] = []
    if not path.exists():
        return records
    for text in path.read_text().splitlines():
        try:
            records.append(json.loads(text))
        except json.JSONDecodeError:
            continue
    return records


class Processes:
    """The processes a run started, by name, each with its log; :meth:`stop_all` ends them."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self._env = {**os.environ, "PYTHONPATH": os.pathsep.join(_python_path())}

    def start(self, name: str, host: Host, module: str, args: list[str]) -> None:
        """``python -m module args`` in ``host``, output to ``<name>.log``."""
        with (self.folder / f"{name}.log").open("wb") as log:
            self.procs[name] = subprocess.Popen(
                host.command([sys.executable, "-m", module, *args]),
                stdout=log,
                stderr=subprocess.STDOUT,
                env=self._env,
                cwd=REPO,
            )

    def log(self, name: str) -> str:
        """What the process wrote so far."""
        return (self.folder / f"{name}.log").read_text(errors="replace")

    def exited(self, name: str) -> bool:
        """Whether the process has ended."""
        return self.procs[name].poll() is not None

    def wait(self, name: str, timeout_s: float) -> int | None:
        """Its exit code, or None if it still runs after ``timeout_s``."""
        try:
            return self.procs[name].wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def signal(self, name: str, signum: int) -> None:
        """Send ``signum`` to the process if it still runs."""
        proc = self.procs[name]
        if proc.poll() is None:
            proc.send_signal(signum)

    def stop_all(self, grace_s: float = 10.0) -> None:
        """SIGTERM every process still running, then SIGKILL what is left after ``grace_s``."""
        for name in self.procs:
            self.signal(name, signal.SIGTERM)
        deadline = time.monotonic() + grace_s
        for proc in self.procs.values():
            try:
                proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _python_path() -> list[str]:
    """The repository first (the processes run this checkout's code), then the caller's."""
    inherited = os.environ.get("PYTHONPATH", "")
    return [str(REPO), *(p for p in inherited.split(os.pathsep) if p)]


def _until(condition: Callable[[], bool], timeout_s: float, what: str) -> None:
    """Poll ``condition`` until it holds; RuntimeError naming ``what`` after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise RuntimeError(f"timed out after {timeout_s:.0f} s waiting for {what}")
        time.sleep(0.05)


def _starts(scenario: Scenario) -> dict[str, tuple[float, float]]:
    """The vehicles' seeded starts, as ``tandem-sim explore`` picks them for the world."""
    from sims.explore import scenario_truth
    from sims.scenario import ExploreScenario
    from sims.starts import resolve_starts

    explore = ExploreScenario(
        world=scenario.world, ugvs=len(scenario.ugvs), mavs=0, seed=scenario.seed
    )
    truth, _ = scenario_truth(explore)
    return dict(zip(scenario.ugvs, resolve_starts(explore, truth), strict=True))


class _Tail:
    """An observer's file read on as it grows: each agent's latest reported iteration and
    its latest presence change (map lines are skipped unparsed)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._offset = 0
        self.iteration_of: dict[str, int] = {}
        self.presence_of: dict[str, str] = {}

    def update(self) -> _Tail:
        """Read the lines written since the last call."""
        if not self.path.exists():
            return self
        with self.path.open("rb") as stream:
            stream.seek(self._offset)
            chunk = stream.read()
        whole = chunk[: chunk.rfind(b"\n") + 1]  # a line still being written waits
        self._offset += len(whole)
        for text in whole.splitlines():
            if b'"type": "map"' in text:
                continue
            record = json.loads(text)
            if record["type"] == "report":
                agent = record["agent"]
                self.iteration_of[agent] = max(
                    self.iteration_of.get(agent, -1), record["iteration"]
                )
            elif record["type"] in ("alive", "gone"):
                self.presence_of[record["agent"]] = record["type"]
        return self

    def reached(self, agents: tuple[str, ...], iteration: int) -> bool:
        """Whether every agent's report of ``iteration`` (or later) has arrived."""
        return all(self.iteration_of.get(a, -1) >= iteration for a in agents)

    def gone(self, agents: tuple[str, ...]) -> bool:
        """Whether every agent's token is gone from this host's view."""
        return all(self.presence_of.get(a) == "gone" for a in agents)


def run_two_hosts(hosts: HostPair, procs: Processes, scenario: Scenario) -> Observation:
    """Run ``scenario`` across ``hosts`` (created, faults not yet set); what it showed.

    The caller owns ``hosts`` and ``procs`` and cleans both up, whatever happens here.
    """
    folder = procs.folder
    seen = Observation(folder=str(folder))
    seen.host_of = dict.fromkeys(scenario.ugvs_a, "a") | dict.fromkeys(scenario.ugvs_b, "b")
    starts = _starts(scenario)
    hosts.add_loss(scenario.loss_percent)
    hosts.limit_bandwidth(scenario.rate)
    lease = ["--lease-s", repr(scenario.router_lease_s)]
    retry = folder / "router-b.json5"
    retry.write_text(json.dumps(ROUTER_B_RETRY), encoding="utf-8")
    procs.start(
        "router-a", hosts.a, "cli.router",
        ["--id", "router-a", "-l", f"tcp/0.0.0.0:{ROUTER_PORT}", *lease],
    )  # fmt: skip
    _until(lambda: "session up" in procs.log("router-a"), 60, "host a's router")
    procs.start(
        "router-b", hosts.b, "cli.router",
        [
            "--id", "router-b", "-l", LOCAL_ROUTER,
            "-e", f"tcp/{hosts.a.address}:{ROUTER_PORT}", *lease, "-c", str(retry),
        ],
    )  # fmt: skip
    _until(lambda: "session up" in procs.log("router-b"), 60, "host b's router")
    for name, host in (("a", hosts.a), ("b", hosts.b)):
        out = folder / f"watch-{name}.jsonl"
        procs.start(
            f"watch-{name}", host, "tests.deploy.watch", ["--out", str(out), "-e", LOCAL_ROUTER]
        )
    _until(
        lambda: all(
            any(r["type"] == "ready" for r in read_lines(folder / f"watch-{n}.jsonl")) for n in "ab"
        ),
        60,
        "the observers",
    )
    seen.started_ns = time.time_ns()
    procs.start(
        "coordinator", hosts.a, "cli.coordinator",
        [
            "--world", scenario.world, "--expect", str(len(scenario.ugvs)),
            "--out", str(folder / "coordinator"), "--result", str(folder / "result.npz"),
            "-m", "client", "-e", LOCAL_ROUTER,
        ],
    )  # fmt: skip
    for agent in scenario.ugvs:
        x_m, y_m = starts[agent]
        procs.start(
            agent, hosts.a if seen.host_of[agent] == "a" else hosts.b, "cli.agent",
            [
                "--id", agent, "--world", scenario.world, f"--start={x_m!r},{y_m!r}",
                "--horizon-m", repr(scenario.horizon_m), "-e", LOCAL_ROUTER,
                "--stand-in-after", repr(scenario.stand_in_after_s),
            ],
        )  # fmt: skip
    tail = _Tail(folder / "watch-a.jsonl")
    tail_b = _Tail(folder / "watch-b.jsonl")

    def running() -> bool:
        return not procs.exited("coordinator")

    _until(
        lambda: (
            tail.update().reached(scenario.ugvs, scenario.outage_after_iteration) or not running()
        ),
        120,
        f"every vehicle's report of iteration {scenario.outage_after_iteration}",
    )
    seen.down_ns = time.time_ns()
    hosts.set_link(up=False)
    # The outage lasts until host a noticed it (b's vehicles left its view) and then ran
    # outage_iterations more: long enough to show a's team at work alone, short enough
    # (whatever the machine's speed) to leave b's team work after it rejoins.
    # (The tests check what happened; an outage that is not noticed ends at the deadline.)
    deadline = time.monotonic() + scenario.max_outage_s
    while running() and time.monotonic() < deadline and not tail.update().gone(scenario.ugvs_b):
        time.sleep(0.05)
    seen.noticed_ns = time.time_ns()
    cut_at = max((tail.iteration_of.get(a, -1) for a in scenario.ugvs_a), default=-1)
    cut_at_b = max((tail_b.update().iteration_of.get(a, -1) for a in scenario.ugvs_b), default=-1)
    while (
        running()
        and time.monotonic() < deadline
        and not (
            tail.update().reached(scenario.ugvs_a, cut_at + scenario.outage_iterations)
            and tail_b.update().reached(scenario.ugvs_b, cut_at_b + scenario.outage_iterations_b)
        )
    ):
        time.sleep(0.05)
    seen.running_at_up = not procs.exited("coordinator")
    hosts.set_link(up=True)
    seen.up_ns = time.time_ns()
    seen.exit_codes["coordinator"] = procs.wait("coordinator", scenario.run_timeout_s)
    for agent in scenario.ugvs:
        seen.exit_codes[agent] = procs.wait(agent, 30)
    seen.ended_ns = time.time_ns()
    for name in ("watch-a", "watch-b", "router-b", "router-a"):
        procs.signal(name, signal.SIGTERM)
        seen.exit_codes[name] = procs.wait(name, 20)
    seen.dropped = hosts.dropped_packets()
    seen.bandwidth = hosts.bandwidth_stats()
    return seen
