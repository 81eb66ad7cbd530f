"""``tandem-sim track``: MAVs over water track drifting targets, one SATA solve per step.

Parse -> :class:`~sims.tracking_runs.TrackConfig` -> :func:`~sims.tracking_runs.run_track`
-> write ``steps.csv``, ``summary.json`` and ``tracked.png`` under ``--out``; ``--record
FILE`` and ``--live`` draw every step's targets and MAV footprints in Foxglove. The
``--algorithm`` choices are the runner registry :data:`~sims.tracking_runs.RUNNERS`: the
coordinator's solvers and ``p2p`` (the local algorithm over Zenoh, one session per MAV).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cli.common import USER_ERRORS, HelpFormatter, check_out_dir, fail, stop_on_signals
from cli.record import add_record_arguments, open_recorder
from cli.track_solve import add_local_arguments
from experiments.errors import ExperimentError
from experiments.plots.tracking import plot_track
from experiments.tables import write_rows
from recording.missions import TrackingView
from sims.errors import SimError
from sims.tracking_runs import RUNNERS, TrackConfig, run_track
from sims.tracking_sim import StepView, TrackScenario

__all__ = ["register", "run"]

PROG = "tandem-sim track"
#: What this command reports as a user error (exit 2): every package root it reaches.
ERRORS: tuple[type[Exception], ...] = (*USER_ERRORS, SimError, ExperimentError)


class _DeprecatedAlias(argparse.Action):
    """An old spelling of a flag: sets the new flag's value and says it is deprecated."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        self.replacement: str = kwargs.pop("replacement")
        super().__init__(option_strings, dest, **kwargs)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: str | Sequence[Any] | None,
        option_string: str | None = None,
    ) -> None:
        print(
            f"{parser.prog}: warning: {option_string} is deprecated; use {self.replacement}",
            file=sys.stderr,
        )
        setattr(namespace, self.dest, values)


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``track`` sub-command."""
    d = TrackScenario()
    p = subparsers.add_parser(
        "track",
        help="dynamic multi-target tracking by MAVs over water",
        description="MAVs over water track drifting targets, one SATA solve per step.",
        formatter_class=HelpFormatter,
    )
    p.add_argument("--robots", type=int, default=d.robots, help="number of MAVs")
    p.add_argument("--targets", type=int, default=d.targets, help="number of targets")
    p.add_argument("--steps", type=int, default=d.steps, help="planning steps")
    p.add_argument("--area-m", type=float, default=d.area_m, help="side of the start area")
    p.add_argument("--fov", choices=("square", "circle"), default=d.fov, help="footprint shape")
    p.add_argument("--fov-size-m", type=float, default=d.fov_size_m, help="half side or radius")
    p.add_argument("--step-m", type=float, default=d.step_m, help="length of a move primitive")
    p.add_argument("--headings", type=int, default=d.headings, help="move primitives besides hover")
    p.add_argument("--motion", choices=("drift", "plume"), default=d.motion, help="target motion")
    p.add_argument("--speed-mps", type=float, default=d.speed_mps, help="target speed")
    p.add_argument(
        "--noise-m", type=float, default=d.noise_m, help="target motion noise per axis and sqrt(s)"
    )
    p.add_argument("--dt-s", type=float, default=d.dt_s, help="duration of one step")
    p.add_argument(
        "--algorithm",
        choices=list(RUNNERS),
        default="local",
        help="a coordinator solver, or p2p: the local algorithm over Zenoh, a session per MAV",
    )
    add_local_arguments(p)
    p.add_argument("--seed", type=int, default=0, help="seeds the scenario and the random solver")
    p.add_argument(
        "-l",
        "--listen",
        default=None,
        metavar="ENDPOINT",
        help="p2p: endpoint the fleet's router listens on; none: a free loopback port",
    )
    p.add_argument(
        "--endpoint",
        dest="listen",
        action=_DeprecatedAlias,
        replacement="--listen",
        metavar="ENDPOINT",
        help="deprecated spelling of --listen",
    )
    p.add_argument("--out", type=Path, default=Path("out/track"), help="folder for the results")
    add_record_arguments(p)
    p.set_defaults(func=run)


def _config(args: argparse.Namespace) -> TrackConfig:
    scenario = TrackScenario(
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
    return TrackConfig(
        scenario=scenario,
        algorithm=args.algorithm,
        h=args.h,
        epsilon=args.epsilon,
        seed=args.seed,
        endpoint=args.listen,
    )


def run(args: argparse.Namespace) -> int:
    """Run the scenario; write steps.csv, summary.json and tracked.png under ``--out``."""
    try:
        config = _config(args)
        check_out_dir(args.out)
        stop = stop_on_signals()
        recorder = None
        if args.record is not None or args.live:
            recorder = open_recorder(
                args.record,
                live=args.live,
                metadata={"command": PROG, "algorithm": config.algorithm},
                prog=PROG,
            )
        with recorder if recorder is not None else contextlib.nullcontext():
            on_step = None
            if recorder is not None:
                view = TrackingView(
                    recorder.context,
                    fov=config.scenario.fov,
                    fov_size_m=config.scenario.fov_size_m,
                )

                def on_step(frame: StepView) -> None:
                    view.step(frame.robot_xy, frame.target_xy, frame.seen, time.time_ns())

            result = run_track(config, stop=stop, on_step=on_step)
        summary = result.to_dict()
        write_rows(args.out / "steps.csv", result.rows())
        summary_path = args.out / "summary.json"
        summary_path.write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
        plot_track(result, args.out / "tracked.png")
    except ERRORS as exc:
        return fail(PROG, exc)
    except OSError as exc:
        return fail(PROG, f"cannot write under {args.out}: {exc.strerror}")
    print(
        f"{args.algorithm}: {summary['tracked_mean']:.2f} of {config.scenario.targets} targets "
        f"tracked per step (min {summary['tracked_min']}, max {summary['tracked_max']}); "
        f"wrote {summary_path}"
    )
    if stop.by_signal:
        print(f"{PROG}: stopped by {stop.name}; the steps so far are written", file=sys.stderr)
        return stop.exit_code
    return 0
