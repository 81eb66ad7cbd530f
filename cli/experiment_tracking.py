"""``tandem-sim experiment tracking``: thesis Fig. 3.4 and the h sweep, as CSV + PNG.

Parse -> :class:`~experiments.tracking.ExperimentConfig` per source -> ``run_cover`` (plus
the authors' reported rows) and ``run_h_sweep`` -> write ``fig34_<source>.csv``,
``fig34_<source>_summary.csv``, ``fig34_<source>.png``, ``h_sweep.csv`` and
``h_sweep.png`` under ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cli.common import USER_ERRORS, HelpFormatter, check_out_dir, fail
from cli.flags import add_quick
from cli.track_solve import add_local_arguments
from experiments.data import SATA_DATA
from experiments.errors import ExperimentError
from experiments.plots.tracking import plot_cover, plot_h_sweep
from experiments.tables import as_dicts, write_rows
from experiments.tracking import (
    ExperimentConfig,
    Source,
    cover_text,
    h_sweep_text,
    run_cover,
    run_h_sweep,
    summarise,
)
from experiments.tracking_reference import authors_reported, check_authors_data
from sims.errors import SimError

__all__ = ["register", "run"]

PROG = "tandem-sim experiment tracking"
#: The authors' benchmark and results, as copied into this repository.
DEFAULT_DATA = SATA_DATA
ERRORS: tuple[type[Exception], ...] = (*USER_ERRORS, SimError, ExperimentError)


def _ints(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}"
        ) from None


def _csv(values: tuple[int, ...]) -> str:
    """A default as the user writes it (``4,8``); argparse parses a string default with ``type``."""
    return ",".join(str(v) for v in values)


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``tracking`` to the ``experiment`` sub-commands."""
    d = ExperimentConfig()
    p = subparsers.add_parser(
        "tracking",
        help="thesis Fig. 3.4: targets covered by algorithm and setting",
        description="Thesis Fig. 3.4 (targets covered) and the h sweep, as CSV and PNG.",
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "--source",
        choices=("authors", "generated", "both"),
        default="both",
        help="the authors' t50 files, freshly generated instances, or both",
    )
    p.add_argument("--data-dir", type=Path, default=DEFAULT_DATA, help="folder holding t50/")
    p.add_argument(
        "--robots", type=_ints, default=_csv(d.robots), help="robot counts, comma-separated"
    )
    p.add_argument("--targets", type=_ints, default=_csv(d.targets), help="generated source only")
    p.add_argument("--degrees", type=_ints, default=_csv(d.degrees), help="average target degrees")
    p.add_argument("--instances", type=int, default=d.instances, help="instances per setting")
    add_local_arguments(p)
    p.add_argument("--h-values", type=_ints, default="1,2,3", help="h sweep (empty: skip)")
    p.add_argument(
        "--h-setting",
        type=_ints,
        default="50,4,12",
        help="targets,degree,robots of the generated instances of the h sweep",
    )
    p.add_argument("--seed", type=int, default=d.seed, help="seeds the generator and random")
    add_quick(
        p,
        {
            "robots": (4, 8),
            "degrees": (2,),
            "instances": 2,
            "h_values": (1, 2),
            "h_setting": (50, 4, 8),
        },
    )
    p.add_argument(
        "--out", type=Path, default=Path("out/experiment-tracking"), help="folder for the results"
    )
    p.set_defaults(func=run)


def _configs(args: argparse.Namespace) -> list[ExperimentConfig]:
    sources: tuple[Source, ...] = (
        ("authors", "generated") if args.source == "both" else (args.source,)
    )
    return [
        ExperimentConfig(
            source=source,
            robots=args.robots,
            targets=(50,) if source == "authors" else args.targets,
            degrees=args.degrees,
            instances=args.instances,
            h=args.h,
            epsilon=args.epsilon,
            seed=args.seed,
            data_dir=args.data_dir if source == "authors" else None,
        )
        for source in sources
    ]


def run(args: argparse.Namespace) -> int:
    """Run the experiments; write CSV and PNG files under ``--out``."""
    out: Path = args.out
    if args.h_values and len(args.h_setting) != 3:  # checked before any long run starts
        return fail(PROG, "--h-setting needs targets,degree,robots")
    try:
        configs = _configs(args)
        if any(cfg.source == "authors" for cfg in configs):
            check_authors_data(args.data_dir)
        check_out_dir(out)
        for cfg in configs:
            rows = run_cover(cfg, progress=print)
            if cfg.source == "authors":
                rows += authors_reported(cfg)
            summary = summarise(rows)
            write_rows(out / f"fig34_{cfg.source}.csv", as_dicts(rows))
            write_rows(out / f"fig34_{cfg.source}_summary.csv", summary)
            plot_cover(summary, out / f"fig34_{cfg.source}.png")
            print(cover_text(summary))
        if args.h_values:
            targets, degree, robots = args.h_setting
            hcfg = ExperimentConfig(
                source="generated",
                robots=(robots,),
                targets=(targets,),
                degrees=(degree,),
                instances=args.instances,
                epsilon=args.epsilon,
                seed=args.seed,
            )
            hrows = run_h_sweep(
                hcfg, args.h_values, targets=targets, degree=degree, robots=robots, progress=print
            )
            write_rows(out / "h_sweep.csv", as_dicts(hrows))
            plot_h_sweep(hrows, out / "h_sweep.png")
            print(h_sweep_text(hrows))
    except ERRORS as exc:
        return fail(PROG, exc)
    except OSError as exc:
        return fail(PROG, f"cannot write under {out}: {exc.strerror}")
    print(f"wrote CSV and PNG files under {out}")
    return 0
