"""The local tracking algorithm run peer to peer over Zenoh, one bus session per robot.

Composition root: it wires ``coordinator.tracking.records`` (robot records on the codec and
the per-robot layered decision) into ``agents.tracking_peer`` (the synchronous flooding
rounds). Each robot gets a client session on a loopback router and a worker thread; one
planning step is ``rounds_needed(h)`` rounds (3 h: the decision of a robot depends on robots
up to 3 h hops away, see ``coordinator.tracking.layered``), after which every robot decides
on the records it gathered. The result equals ``coordinator.tracking.local.run_local``
exactly, because the gathered records are exactly those of ``cut_view(problem, robot, 3 h)``.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from types import TracebackType

from agents.tracking_peer import (
    TRACK_QOS,
    FloodMode,
    PeerConfig,
    PeerStats,
    StepInput,
    TrackingPeer,
)
from agents.tracking_worker import PeerWorker
from coordinator.tracking.errors import TrackingError
from coordinator.tracking.layered import LocalDecision
from coordinator.tracking.model import TrackingProblem, covered_targets, wta_objective
from coordinator.tracking.records import LayeredDecider, encode_robot
from coordinator.tracking.solver import TrackingSolution
from coordinator.tracking.views import rounds_needed
from protocol.bus import Bus, Publisher
from protocol.bus_config import BusConfig
from protocol.errors import ProtocolError
from sims.errors import TrackingRunError

__all__ = ["P2PConfig", "P2PFleet", "P2PSolver", "P2PStep"]

#: Above this many sessions in one process, Zenoh's shared memory is turned off.
_SHM_LIMIT = 200


@dataclass(frozen=True, slots=True, kw_only=True)
class P2PConfig:
    """Parameters of an in-process peer-to-peer fleet.

    Attributes:
        endpoint: Loopback endpoint the router listens on (e.g. ``tcp/127.0.0.1:7447``).
        h: Layers of the local algorithm (rounds = 3 h).
        epsilon: Grid step of the local algorithm.
        fleet: Fleet name in the keys.
        round_timeout_s: Deadline of one round.
        resend_after_s: Least wait without progress before a stalled robot re-sends.
        resend_max_s: Longest wait between two re-sends of one stall (the wait doubles).
        flood: ``"all"`` or ``"new"`` (see ``agents.tracking_peer.PeerConfig``).
        matched_timeout_s: How long to wait for publishers to match before a step.
    """

    endpoint: str
    h: int = 2
    epsilon: float = 0.1
    fleet: str = "track"
    round_timeout_s: float = 60.0
    resend_after_s: float = 0.2
    resend_max_s: float = 2.0
    flood: FloodMode = "all"
    matched_timeout_s: float = 10.0

    def __post_init__(self) -> None:
        if self.h < 1:
            raise TrackingRunError(f"h must be >= 1, got {self.h}")
        if not (math.isfinite(self.epsilon) and self.epsilon > 0):
            raise TrackingRunError(f"epsilon must be finite and > 0, got {self.epsilon}")
        if not self.matched_timeout_s > 0:
            raise TrackingRunError(f"matched_timeout_s must be > 0, got {self.matched_timeout_s}")
        if not 0 < self.resend_after_s <= self.resend_max_s:
            raise TrackingRunError(
                f"resend_after_s must be > 0 and <= resend_max_s ({self.resend_max_s}), "
                f"got {self.resend_after_s}"
            )


@dataclass(frozen=True, slots=True, kw_only=True)
class P2PStep:
    """One planning step run peer to peer: every robot's decision and traffic."""

    step: int
    chosen: dict[int, int]
    x: dict[int, float]
    rounds: int
    peers: dict[int, PeerStats]
    wall_s: float

    @property
    def bytes_sent(self) -> int:
        """Payload bytes put on the bus by all robots (re-sends included)."""
        return sum(s.bytes_sent + s.bytes_resent for s in self.peers.values())

    @property
    def bytes_received(self) -> int:
        """Payload bytes taken off the bus by all robots."""
        return sum(s.bytes_received for s in self.peers.values())

    @property
    def messages_sent(self) -> int:
        """Messages put on the bus by all robots (re-sends included)."""
        return sum(s.messages_sent + s.messages_resent for s in self.peers.values())


class P2PFleet:
    """A router session plus one client session and worker thread per robot."""

    def __init__(self, robot_ids: Sequence[int], config: P2PConfig) -> None:
        if not robot_ids or len(set(robot_ids)) != len(robot_ids):
            raise TrackingRunError("a fleet needs at least one robot and distinct robot ids")
        self.robot_ids = tuple(sorted(robot_ids))
        self.config = config
        self.rounds = rounds_needed(config.h)
        self._stack = contextlib.ExitStack()
        self._workers: dict[int, PeerWorker[LocalDecision]] = {}
        self._buses: dict[int, Bus] = {}

    def __enter__(self) -> P2PFleet:
        try:
            self._open()
        except BaseException:
            self._stack.close()
            raise
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._stack.close()

    def _open(self) -> None:
        cfg = self.config
        shm = False if len(self.robot_ids) + 1 > _SHM_LIMIT else None
        self._stack.enter_context(
            Bus(BusConfig(mode="router", listen=(cfg.endpoint,), shared_memory=shm))
        )
        decider = LayeredDecider(h=cfg.h, epsilon=cfg.epsilon)
        for rid in self.robot_ids:
            bus = self._stack.enter_context(
                Bus(BusConfig(mode="client", connect=(cfg.endpoint,), shared_memory=shm))
            )
            peer_cfg = PeerConfig(
                fleet=cfg.fleet,
                agent_id=str(rid),
                rounds=self.rounds,
                round_timeout_s=cfg.round_timeout_s,
                resend_after_s=cfg.resend_after_s,
                resend_max_s=cfg.resend_max_s,
                flood=cfg.flood,
            )
            worker = PeerWorker(TrackingPeer(bus, peer_cfg, decider))
            worker.start()
            self._stack.callback(worker.stop, 10.0)
            self._workers[rid] = worker
            self._buses[rid] = bus

    def _publisher(self, rid: int) -> Publisher:
        """Robot ``rid``'s round publisher on its session (declared once, by its peer)."""
        return self._buses[rid].publisher(self._workers[rid].peer.key, TRACK_QOS)

    def solve_step(self, problem: TrackingProblem, step: int) -> P2PStep:
        """Run one step on ``problem`` (its robots must be this fleet's robots).

        Raises:
            TrackingRunError: A robot's round timed out, its thread failed, or a record it
                received was malformed or inconsistent.
        """
        if tuple(r.robot_id for r in problem.robots) != self.robot_ids:
            raise TrackingRunError("the problem's robots differ from the fleet's robots")
        t0 = time.perf_counter()
        graph = problem.communication_graph()
        for rid, nbrs in graph.items():
            self._workers[rid].peer.listen_to(str(n) for n in nbrs)
        pubs = [self._publisher(rid) for rid, nbrs in graph.items() if nbrs]
        # A put before its subscriber is known is dropped, so every subscription is declared
        # (above) before any robot starts, and the start waits for the publishers to match.
        # matched() only tells that some subscriber is known; a neighbour still unknown at
        # round 0 is caught up by the stalled re-send, so a False here only costs time.
        self._buses[self.robot_ids[0]].wait_matched(pubs, self.config.matched_timeout_s)
        for r in problem.robots:
            self._workers[r.robot_id].submit(
                StepInput(
                    step=step,
                    record=encode_robot(r),
                    neighbours=tuple(str(n) for n in graph[r.robot_id]),
                )
            )
        budget = self.rounds * self.config.round_timeout_s + 60.0
        chosen: dict[int, int] = {}
        x: dict[int, float] = {}
        peers: dict[int, PeerStats] = {}
        failed: list[str] = []
        for rid in self.robot_ids:
            try:
                res = self._workers[rid].result(budget)
            except (TimeoutError, TrackingError, ProtocolError) as exc:
                failed.append(f"robot {rid}: {exc}")
                continue
            peers[rid] = res.stats
            if res.decision is None:
                failed.append(f"robot {rid} heard nothing from {', '.join(res.missing)}")
                continue
            chosen[rid] = res.decision.chosen
            x.update(res.decision.x)
        if failed:
            raise TrackingRunError(f"step {step} failed: " + "; ".join(failed))
        return P2PStep(
            step=step,
            chosen=chosen,
            x=x,
            rounds=max(s.rounds for s in peers.values()),
            peers=peers,
            wall_s=time.perf_counter() - t0,
        )


class P2PSolver:
    """A ``TrackingSolver`` that runs each solve as the next step of an open fleet."""

    def __init__(self, fleet: P2PFleet) -> None:
        self.fleet = fleet
        self.steps: list[P2PStep] = []

    def solve(self, problem: TrackingProblem) -> TrackingSolution:
        """One peer-to-peer step; ``rounds`` is the rounds the robots ran."""
        t0 = time.perf_counter()
        res = self.fleet.solve_step(problem, len(self.steps))
        self.steps.append(res)
        problem.validate_choice(res.chosen)
        return TrackingSolution(
            chosen=res.chosen,
            objective=wta_objective(problem, res.chosen),
            covered=covered_targets(problem, res.chosen),
            solve_time_s=time.perf_counter() - t0,
            rounds=res.rounds,
            proven_optimal=False,
            fractional=res.x,
            bytes_sent=res.bytes_sent,
            bytes_received=res.bytes_received,
        )
