"""Peer-to-peer local tracking: rounds, bytes and wall time per step for 100 MAVs.

Run: python benchmarks/bench_tracking_p2p.py [--robots 100] [--steps 5] [--flood all|new].
The same dynamic scenario (seeded) runs twice: with the centralized local algorithm
(``run_local``, the baseline) and peer to peer over Zenoh (one client session and thread
per robot, one router, loopback TCP). The P2P run must choose exactly what the baseline
chooses; the script prints per-step medians and the P2P / centralized wall-time ratio, and
the process CPU time per step (every thread, Zenoh's included), which a busy machine
disturbs less than wall time.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np
from bench_args import at_least, positive_s

from coordinator.tracking.local import LocalSolver
from coordinator.tracking.model import TrackingProblem
from coordinator.tracking.solver import TrackingSolution
from sims.endpoints import free_loopback_endpoint
from sims.tracking_p2p import P2PConfig, P2PFleet, P2PSolver
from sims.tracking_sim import TrackScenario, run_scenario


class Timed:
    """Wraps a solver, keeping each step's wall time, CPU time and choice."""

    def __init__(self, inner: LocalSolver | P2PSolver) -> None:
        self.inner = inner
        self.wall_s: list[float] = []
        self.cpu_s: list[float] = []
        self.chosen: list[dict[int, int]] = []

    def solve(self, problem: TrackingProblem) -> TrackingSolution:
        """Solve and record."""
        t0, c0 = time.perf_counter(), time.process_time()
        sol = self.inner.solve(problem)
        self.wall_s.append(time.perf_counter() - t0)
        self.cpu_s.append(time.process_time() - c0)
        self.chosen.append(sol.chosen)
        return sol


def main(argv: list[str] | None = None) -> int:
    """Run both executions and print the table."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--robots", type=at_least(1), default=100)
    ap.add_argument("--targets", type=at_least(1), default=200)
    ap.add_argument("--area-m", type=positive_s, default=250.0)
    ap.add_argument("--steps", type=at_least(1), default=5)
    ap.add_argument("--h", type=at_least(0), default=2)
    ap.add_argument("--flood", choices=("all", "new"), default="all")
    args = ap.parse_args(argv)
    sc = TrackScenario(
        robots=args.robots, targets=args.targets, steps=args.steps, area_m=args.area_m
    )
    base = Timed(LocalSolver(h=args.h, epsilon=0.1))
    run_scenario(sc, base, np.random.default_rng(0))
    cfg = P2PConfig(endpoint=free_loopback_endpoint(), h=args.h, flood=args.flood)
    t_open = time.perf_counter()
    with P2PFleet(range(args.robots), cfg) as fleet:
        opened = time.perf_counter() - t_open
        p2p_solver = P2PSolver(fleet)
        p2p = Timed(p2p_solver)
        run_scenario(sc, p2p, np.random.default_rng(0))
    same = p2p.chosen == base.chosen
    steps = p2p_solver.steps
    print(
        f"{args.robots} robots, {args.targets} targets, {args.steps} steps, h = {args.h}, "
        f"flood = {args.flood}; fleet opened in {opened:.2f} s"
    )
    print(f"  P2P choices equal centralized local on every step: {same}")
    print(f"  rounds per step: {sorted({s.rounds for s in steps})}")
    first = [sum(p.bytes_sent for p in s.peers.values()) for s in steps]
    resent_b = [sum(p.bytes_resent for p in s.peers.values()) for s in steps]
    med = statistics.median
    print(
        "  messages sent per step (median, re-sends included): "
        f"{med(s.messages_sent for s in steps):.0f}"
    )
    print(
        f"  bytes sent per step (median): {med(first):.0f} first sends "
        f"({med(first) / args.robots:.0f} per robot) + {med(resent_b):.0f} re-sent"
    )
    print(f"  bytes received per step (median): {med(s.bytes_received for s in steps):.0f}")
    resent = sum(p.messages_resent for s in steps for p in s.peers.values())
    print(f"  re-sent messages over the run: {resent}")
    mb, mp = statistics.median(base.wall_s), statistics.median(p2p.wall_s)
    print(
        f"  wall time per step: centralized local {mb * 1e3:.0f} ms, P2P {mp * 1e3:.0f} ms; "
        f"ratio P2P / centralized {mp / mb:.2f}x"
    )
    cb, cp = statistics.median(base.cpu_s), statistics.median(p2p.cpu_s)
    print(
        f"  CPU time per step: centralized local {cb * 1e3:.0f} ms, P2P {cp * 1e3:.0f} ms; "
        f"ratio P2P / centralized {cp / cb:.2f}x"
    )
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
