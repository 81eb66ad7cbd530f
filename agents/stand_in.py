"""Hosting the coordinator role for a team that cannot reach the centre (issue 11).

Dewan et al. 2013 §IV plan each team on its own when the fleet is spread out; in a deployed
fleet a team may also lose the central coordinator (a cut link, a dead base station). A UGV
process started with a stand-in delay (``tandem-agent --stand-in-after S``) declares a
*standby* token (``tandem/<fleet>/alive/standby/<id>/<zid>``) and elects, every turn of its
loop, who hosts the team's coordinator:

- the central coordinator was seen and has been out of reach for ``after_s`` seconds, and
- this UGV has the lowest id (natural order: ``ugv2`` before ``ugv10``) of the standby tokens
  it can reach, its own included.

Every UGV of a cut-off team sees the same tokens, so one of them starts the stand-in: a
coordinator process (``command``, e.g. ``tandem-coordinator --stand-in-for ugv3 ...``) that
plans for whoever it reaches (:mod:`coordinator.services.stand_in`). It runs in its own
session (so it is one more process, not a thread competing with the vehicle's loop) and in
its own process group (a Ctrl-C at the agent's terminal ends the agent, which ends the stand-in
through its pipe). Its standard input is a pipe from this agent: closing it (the agent
ends, or is killed: the kernel closes it) tells the stand-in to hand back.

The stand-in plans as the centre does: whenever the centre's token appears, the host asks
it how it plans (``coord/settings``: its allocator and a ``--config`` file of its planning
settings, :mod:`coordinator.services.settings`) and starts the stand-in with them. Before
any answer, or after a stand-in started with them failed, it starts with the defaults.

The stand-in hands back by itself when it sees the centre's token again, or a lower standby
token: it ends, and this host reaps it. The host never starts a second one while the first
runs; if it ended while the centre is still away (killed, or failed: its exit code is logged),
another starts ``after_s`` later.
"""

from __future__ import annotations

import contextlib
import logging
import math
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

from protocol import codec, keys
from protocol.loop import Clock, OwnerLoop, Presence
from protocol.messages import PlannerSettings
from protocol.port import BusPort

__all__ = ["StandInHost"]

log = logging.getLogger(__name__)

#: How long a stand-in gets to hand back after its host closed its pipe, before it is killed
#: (it ends at its next turn; its team's next standby takes over either way).
CLOSE_WAIT_S = 3.0
#: How long a stand-in gets to end after the run did: one that ended the run writes its
#: results first (a map.png of a building-sized map takes seconds; killed at 3 s, it had
#: written summary.json and result.npz but no map.png).
FINISH_WAIT_S = 120.0
#: How long the host waits for the centre's answer to a settings query.
SETTINGS_QUERY_S = 2.0


class StandInHost:
    """Elects this UGV to host its team's coordinator, and runs that process.

    Args:
        agent_id: this UGV.
        fleet: the fleet.
        after_s: how long the centre must be out of reach before a stand-in starts.
        command: the stand-in coordinator's command line.
        clock: the agent's clock.
        out_dir: where each stand-in writes its outputs (``stand-in-N`` folders: its
            ``--out`` and ``--result``); None: not written.
    """

    def __init__(
        self,
        agent_id: str,
        *,
        fleet: str,
        after_s: float,
        command: Sequence[str],
        clock: Clock,
        out_dir: Path | None = None,
    ) -> None:
        if not (math.isfinite(after_s) and after_s > 0):
            raise ValueError(f"the stand-in delay must be > 0 s, got {after_s}")
        self.agent_id = keys.check_chunk(agent_id, "agent id")
        self.fleet = fleet
        self.after_s = after_s
        self.command = list(command)
        self.clock = clock
        self.out_dir = out_dir
        #: The standby tokens this agent reaches.
        self.standby = Presence()
        #: How many stand-ins this host started.
        self.started = 0
        self._process: subprocess.Popen[bytes] | None = None
        self._centre_lost_at: float | None = None
        #: How the centre plans (its answer to the last settings query); None: defaults.
        self.settings: PlannerSettings | None = None
        self._started_with: PlannerSettings | None = None
        self._loop: OwnerLoop | None = None
        self._centre_was_present = False
        self._files = tempfile.TemporaryDirectory(prefix="tandem-stand-in-")

    def watch(self, loop: OwnerLoop, bus: BusPort) -> None:
        """Watch the standby tokens (apart from the coordinators') and declare this one's."""
        loop.watch(keys.alive_pattern(self.fleet, "standby"), presence=self.standby)
        bus.declare_token(keys.alive_key(self.fleet, "standby", self.agent_id, bus.zid))
        self._loop = loop

    def take_settings(self, key: str, payload: bytes) -> None:
        """An answer to the settings query: kept if the centre gave it."""
        settings = codec.decode(payload, PlannerSettings)
        if settings.issuer != keys.COORD_ID:
            return  # a stand-in's: it has the centre's, or the defaults
        if settings != self.settings:
            log.info(
                "%s: a stand-in would plan as the centre does: allocator %s",
                self.agent_id,
                settings.allocator,
            )
        self.settings = settings

    def stand_in_command(self) -> list[str]:
        """The stand-in's command line: ``command`` and how the centre plans, if known."""
        command = list(self.command)
        if self.out_dir is not None:
            out = self.out_dir / f"stand-in-{self.started + 1}"
            command += ["--out", str(out), "--result", str(out / "result.npz")]
        settings = self.settings
        if settings is None:
            return command
        path = Path(self._files.name) / "centre.toml"
        path.write_text(settings.config_toml, encoding="utf-8")
        return [*command, "--allocator", settings.allocator, "--config", str(path)]

    @property
    def running(self) -> bool:
        """Whether this host's stand-in process runs."""
        return self._process is not None and self._process.poll() is None

    def elected(self) -> bool:
        """Whether this UGV has the lowest id of the standby tokens it reaches."""
        ids = {*self.standby.ids(), self.agent_id}
        return min(ids, key=keys.natural_key) == self.agent_id

    def tick(self, *, centre_present: bool, centre_seen: bool) -> None:
        """One election: start the stand-in when due, reap it when it handed back."""
        self._reap()
        if centre_present and not self._centre_was_present and self._loop is not None:
            key = keys.coord_key(self.fleet, keys.SETTINGS_TOPIC)
            self._loop.ask(key, self.take_settings, timeout_s=SETTINGS_QUERY_S)
        self._centre_was_present = centre_present
        now = self.clock()
        if centre_present or not centre_seen:
            self._centre_lost_at = None
            return
        if self._centre_lost_at is None:
            self._centre_lost_at = now
        if self.running or now - self._centre_lost_at < self.after_s or not self.elected():
            return
        log.warning(
            "%s: the central coordinator has been out of reach for %.0f s and %s has the "
            "lowest standby id here: starting a stand-in coordinator for this team",
            self.agent_id,
            now - self._centre_lost_at,
            self.agent_id,
        )
        # Its own session: Ctrl-C at this terminal reaches the agent, which closes the pipe.
        self._started_with = self.settings
        self._process = subprocess.Popen(
            self.stand_in_command(), stdin=subprocess.PIPE, start_new_session=True
        )
        self.started += 1

    def _reap(self) -> None:
        process = self._process
        if process is None or process.poll() is None:
            return
        log.info(
            "%s: the stand-in coordinator ended (exit code %d)", self.agent_id, process.returncode
        )
        self._close_pipe(process)
        self._process = None
        # A failure exit (a bad allocator, a config it refused), not a signal (killed -9).
        if process.returncode > 0 and self._started_with is not None:
            log.warning(
                "%s: the stand-in failed with the centre's settings: the next starts with "
                "the defaults",
                self.agent_id,
            )
            self.settings = None
        if self._centre_lost_at is not None:
            # The delay starts again: a stand-in that fails at once (a bad world, a broken
            # install) is retried every ``after_s``, not at every turn of the loop.
            self._centre_lost_at = self.clock()

    def close(self, *, run_over: bool = False) -> None:
        """Tell a running stand-in to hand back (close its pipe); kill it if it lingers:
        after :data:`CLOSE_WAIT_S`, or :data:`FINISH_WAIT_S` when the run is over (the
        stand-in may be writing the results of the run it ended)."""
        process, self._process = self._process, None
        if process is not None:
            self._close_pipe(process)
            wait_s = FINISH_WAIT_S if run_over else CLOSE_WAIT_S
            if run_over and process.poll() is None:
                log.info(
                    "%s: waiting up to %.0f s for the stand-in to end (it may be writing the "
                    "run's results)",
                    self.agent_id,
                    wait_s,
                )
            try:
                process.wait(wait_s)
            except subprocess.TimeoutExpired:
                log.warning(
                    "%s: the stand-in did not end in %.0f s: killing it",
                    self.agent_id,
                    wait_s,
                )
                process.kill()
                process.wait()
        self._files.cleanup()

    @staticmethod
    def _close_pipe(process: subprocess.Popen[bytes]) -> None:
        if process.stdin is not None and not process.stdin.closed:
            with contextlib.suppress(OSError):  # already gone
                process.stdin.close()
