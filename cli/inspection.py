"""``tandem-sim inspect``: plan watchman tours and have the simulated fleet execute them.

Writes ``OUT/inspect.json`` (planned vs travelled length per robot, as in thesis Table 2.2,
and the targets the robots' cameras actually saw) and ``OUT/inspect.png``. ``--record FILE``
records the run's bus (the routes sent, the robots' reports) with the tours, viewpoints and
targets as Foxglove channels; ``--live`` streams them to Foxglove.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cli.common import CliError, HelpFormatter, fail
from cli.record import add_record_arguments, open_recorder
from coordinator.errors import CoordinatorError
from coordinator.services.inspection import InspectionRun
from coordinator.watchman import (
    SOLVERS,
    DepotMode,
    InspectionProblem,
    WatchmanPlan,
    load_problem,
    make_solver,
    plan_inspection,
)
from experiments.plots.watchman import plot_inspection
from gridmap.errors import GridMapError
from protocol.bus import Bus
from recording import BusRecorder, Recorder
from recording.missions import log_inspection_problem
from sims.errors import SimError
from sims.inspection import InspectionScenario, execute_plan

PROG = "tandem-sim inspect"


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``inspect`` sub-command."""
    p = subparsers.add_parser(
        "inspect",
        help="plan watchman tours and fly them in simulation",
        description="Plan watchman tours (thesis ch. 2), send each robot its route over the "
        "bus, fly or drive them in simulation and compare planned with travelled.",
        formatter_class=HelpFormatter,
    )
    p.add_argument("file", type=Path, help="inspection problem file (.yaml/.json)")
    p.add_argument("--robots", type=int, default=2, help="number of robots")
    p.add_argument(
        "--depots",
        choices=[m.value for m in DepotMode],
        default="interchangeable",
        help="where robots start and finish (thesis §2.4 depot scenarios)",
    )
    p.add_argument(
        "--solver", choices=list(SOLVERS), default="heuristic", help="GTSP solver (registry name)"
    )
    p.add_argument("--time-limit", type=float, default=10.0, help="solver time limit, s")
    p.add_argument("--speed-mps", type=float, default=1.0, help="robot speed in m/s")
    p.add_argument("--kind", choices=["ugv", "mav"], default="mav", help="what the robots are")
    p.add_argument(
        "--position-noise-m", type=float, default=0.0, help="tracking error (std dev) per pose"
    )
    p.add_argument("--seed", type=int, default=0, help="seeds the tracking error")
    p.add_argument("--out", type=Path, default=Path("out-inspect"), help="folder for the results")
    add_record_arguments(p)
    p.set_defaults(func=run)


def summarise(problem: InspectionProblem, plan: WatchmanPlan, run: InspectionRun) -> dict[str, Any]:
    """The inspect.json document."""
    seen = sorted(run.seen)
    robots: list[dict[str, Any]] = [
        {
            "id": agent,
            "viewpoints": list(plan.tours[i]),
            "planned_m": round(outcome.planned_m, 6),
            "travelled_m": round(outcome.travelled_m, 6),
            "reported": outcome.reported,
            "seen_targets": sorted(outcome.seen),
        }
        for i, (agent, outcome) in enumerate(run.robots.items())
    ]
    return {
        "robots": robots,
        "targets": len(problem.targets),
        "seen_targets": seen,
        "all_targets_seen": len(seen) == len(problem.targets),
        "planned_total_m": round(plan.total_length, 6),
        "travelled_total_m": round(sum(o.travelled_m for o in run.robots.values()), 6),
        "proven_optimal": plan.proven_optimal,
        "gap": plan.gap if plan.has_bound else None,
        "solve_time_s": plan.solve_time_s,
        "execution_wall_time_s": run.wall_time_s,
        "rejected_messages": dict(run.rejected),
    }


def run(args: argparse.Namespace) -> int:
    """Plan, execute, write the outputs; exit 0 when every target was seen."""
    try:
        scenario = InspectionScenario(
            speed_mps=args.speed_mps,
            kind=args.kind,
            position_noise_m=args.position_noise_m,
            seed=args.seed,
        )
        problem = load_problem(args.file)
        plan = plan_inspection(
            problem,
            args.robots,
            DepotMode(args.depots),
            make_solver(args.solver, args.time_limit, len(problem.viewpoints)),
        )
        recorder = (
            open_recorder(
                args.record,
                live=args.live,
                metadata={"fleet": scenario.fleet, "command": PROG, "problem": str(args.file)},
                prog=PROG,
            )
            if args.record is not None or args.live
            else None
        )
    except (CoordinatorError, SimError, GridMapError, CliError) as exc:
        return fail(PROG, exc)
    with recorder if recorder is not None else contextlib.nullcontext():
        result = execute_plan(
            problem, plan, scenario, watch=_recording(recorder, problem, scenario)
        )
    summary = summarise(problem, plan, result)
    try:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "inspect.json").write_text(json.dumps(summary, indent=2) + "\n")
        plot_inspection(problem, plan, result, args.out / "inspect.png")
    except OSError as exc:
        return fail(PROG, f"cannot write to {args.out}: {exc.strerror}")
    print(
        f"planned {summary['planned_total_m']:.2f} m, travelled "
        f"{summary['travelled_total_m']:.2f} m, "
        f"{len(summary['seen_targets'])}/{summary['targets']} targets seen; "
        f"wrote {args.out / 'inspect.json'}"
    )
    return 0 if summary["all_targets_seen"] else 1


def _recording(
    recorder: Recorder | None, problem: InspectionProblem, scenario: InspectionScenario
) -> Callable[[Bus], BusRecorder] | None:
    """What ``execute_plan`` enters with its router session: a bus recorder (None: nothing)."""
    if recorder is None:
        return None
    log_inspection_problem(
        recorder.context,
        list(problem.targets),
        [v.xy for v in problem.viewpoints],
        time.time_ns(),
    )

    def watch(bus: Bus) -> BusRecorder:
        return BusRecorder(bus, recorder, fleet=scenario.fleet)

    return watch
