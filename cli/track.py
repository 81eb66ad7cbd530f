"""``tandem-sim track``: MAVs over water track drifting targets, one SATA solve per step."""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import statistics
import sys
from pathlib import Path
from typing import Any

import numpy as np

from coordinator.tracking import SOLVERS, SolverOptions, TrackingSolver
from coordinator.tracking.errors import TrackingError
from protocol.errors import ProtocolError
from sims.endpoints import free_loopback_endpoint
from sims.errors import SimError
from sims.tracking_p2p import P2PConfig, P2PFleet, P2PSolver
from sims.tracking_sim import StepRecord, TrackScenario, run_scenario

__all__ = ["register", "run"]

#: Centralized solvers plus the local algorithm run peer to peer over Zenoh.
TRACK_ALGORITHMS = (*SOLVERS, "p2p")


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``track`` sub-command."""
    d = TrackScenario()
    p = subparsers.add_parser("track", help="dynamic multi-target tracking by MAVs over water")
    p.add_argument("--robots", type=int, default=d.robots)
    p.add_argument("--targets", type=int, default=d.targets)
    p.add_argument("--steps", type=int, default=d.steps)
    p.add_argument("--area-m", type=float, default=d.area_m, help="side of the start area")
    p.add_argument("--fov", choices=("square", "circle"), default=d.fov)
    p.add_argument("--fov-size-m", type=float, default=d.fov_size_m, help="half side or radius")
    p.add_argument("--step-m", type=float, default=d.step_m, help="length of a move primitive")
    p.add_argument("--headings", type=int, default=d.headings, help="move primitives besides hover")
    p.add_argument("--motion", choices=("drift", "plume"), default=d.motion)
    p.add_argument("--speed-mps", type=float, default=d.speed_mps)
    p.add_argument("--noise-m", type=float, default=d.noise_m)
    p.add_argument("--dt-s", type=float, default=d.dt_s)
    p.add_argument("--algorithm", choices=TRACK_ALGORITHMS, default="local")
    p.add_argument("--h", type=int, default=2, help="layers of the local algorithm (>= 1)")
    p.add_argument("--epsilon", type=float, default=0.1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--endpoint", default=None, help="p2p: router endpoint (default: free port)")
    p.add_argument("--out", type=Path, default=Path("out/track"))
    p.set_defaults(func=run)


def _scenario(args: argparse.Namespace) -> TrackScenario:
    return TrackScenario(
        robots=args.robots,
        targets=args.targets,
        steps=args.steps,
        area_m=args.area_m,
        fov=args.fov,
        fov_size_m=args.fov_size_m,
        step_m=args.step_m,
        headings=args.headings,
        motion=args.motion,
        speed_mps=args.speed_mps,
        noise_m=args.noise_m,
        dt_s=args.dt_s,
    )


def _write(out: Path, rows: list[dict[str, Any]], summary: dict[str, Any]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "steps.csv", "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot([r["step"] for r in rows], [r["tracked"] for r in rows], label="tracked")
    ax.plot(
        [r["step"] for r in rows], [r["predicted_covered"] for r in rows], "--", label="predicted"
    )
    ax.set_xlabel("step")
    ax.set_ylabel("targets")
    ax.set_title(f"{summary['algorithm']}: {summary['robots']} MAVs, {summary['targets']} targets")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "tracked.png", dpi=100)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    """Run the scenario; write steps.csv, summary.json and tracked.png under ``--out``."""
    try:
        scenario = _scenario(args)
        rng = np.random.default_rng(args.seed)
        with contextlib.ExitStack() as stack:
            p2p: P2PSolver | None = None
            solver: TrackingSolver
            if args.algorithm == "p2p":
                cfg = P2PConfig(
                    endpoint=args.endpoint or free_loopback_endpoint(),
                    h=args.h,
                    epsilon=args.epsilon,
                )
                fleet = stack.enter_context(P2PFleet(range(scenario.robots), cfg))
                solver = p2p = P2PSolver(fleet)
            else:
                options = SolverOptions(h=args.h, epsilon=args.epsilon, seed=args.seed)
                solver = SOLVERS[args.algorithm](options)
            records: list[StepRecord] = run_scenario(scenario, solver, rng)
    except (SimError, TrackingError, ProtocolError) as exc:
        print(f"track: {exc}", file=sys.stderr)
        return 2
    rows: list[dict[str, Any]] = []
    for k, rec in enumerate(records):
        step = p2p.steps[k] if p2p is not None else None
        rows.append(
            {
                "step": rec.step,
                "tracked": rec.tracked,
                "predicted_covered": rec.predicted_covered,
                "solve_time_s": rec.solve_time_s,
                "rounds": rec.rounds,
                "bytes_sent": step.bytes_sent if step else 0,
                "bytes_received": step.bytes_received if step else 0,
            }
        )
    tracked = [r.tracked for r in records]
    summary = {
        "algorithm": args.algorithm,
        "robots": scenario.robots,
        "targets": scenario.targets,
        "steps": scenario.steps,
        "motion": scenario.motion,
        "fov": scenario.fov,
        "seed": args.seed,
        "h": args.h,
        "tracked_mean": statistics.fmean(tracked),
        "tracked_min": min(tracked),
        "tracked_max": max(tracked),
        "solve_time_s_mean": statistics.fmean(r.solve_time_s for r in records),
        "rounds_per_step": max(r.rounds for r in records),
        "bytes_sent_per_step": statistics.fmean(r["bytes_sent"] for r in rows),
    }
    try:
        _write(args.out, rows, summary)
    except OSError as exc:
        print(f"track: cannot write under {args.out}: {exc.strerror}", file=sys.stderr)
        return 2
    print(
        f"{args.algorithm}: {summary['tracked_mean']:.2f} of {scenario.targets} targets tracked "
        f"per step (min {summary['tracked_min']}, max {summary['tracked_max']}); "
        f"wrote {args.out / 'summary.json'}"
    )
    return 0
