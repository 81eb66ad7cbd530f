"""``tandem-sim experiment-tracking``: thesis Fig. 3.4 and the h sweep, as CSV + PNG."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from coordinator.tracking.errors import TrackingError
from experiments.tracking import (
    CoverRow,
    ExperimentConfig,
    HRow,
    Source,
    as_dicts,
    authors_reported,
    run_cover,
    run_h_sweep,
    summarise,
    write_rows,
)
from sims.errors import SimError

__all__ = ["register", "run"]

#: The authors' benchmark folder, found relative to this checkout.
DEFAULT_DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "sata"


def _ints(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}"
        ) from None


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``experiment-tracking`` sub-command."""
    p = subparsers.add_parser(
        "experiment-tracking", help="thesis Fig. 3.4: targets covered by algorithm and setting"
    )
    p.add_argument("--source", choices=("authors", "generated", "both"), default="both")
    p.add_argument("--data-dir", type=Path, default=DEFAULT_DATA, help="folder holding t50/")
    p.add_argument("--robots", type=_ints, default=(4, 8, 12, 16, 20))
    p.add_argument("--targets", type=_ints, default=(50,), help="generated source only")
    p.add_argument("--degrees", type=_ints, default=(2, 4, 8))
    p.add_argument("--instances", type=int, default=10)
    p.add_argument("--h", type=int, default=2)
    p.add_argument("--epsilon", type=float, default=0.1)
    p.add_argument("--h-values", type=_ints, default=(1, 2, 3), help="h sweep (empty: skip)")
    p.add_argument(
        "--h-setting",
        type=_ints,
        default=(50, 4, 12),
        help="targets,degree,robots of the generated instances of the h sweep",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("out/experiment-tracking"))
    p.set_defaults(func=run)


def _plot_cover(rows: list[CoverRow], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary = summarise(rows)
    panels = sorted({(int(s["targets"]), int(s["degree"])) for s in summary})
    fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 3.4), squeeze=False)
    for ax, (targets, degree) in zip(axes[0], panels, strict=True):
        for algorithm in sorted({str(s["algorithm"]) for s in summary}):
            pts = [
                s
                for s in summary
                if (s["targets"], s["degree"], s["algorithm"]) == (targets, degree, algorithm)
            ]
            xs = [float(s["robots"]) for s in pts]
            mean = [float(s["covered_mean"]) for s in pts]
            lo = [m - float(s["covered_min"]) for m, s in zip(mean, pts, strict=True)]
            hi = [float(s["covered_max"]) - m for m, s in zip(mean, pts, strict=True)]
            style = "--" if algorithm.startswith("authors") else "-"
            ax.errorbar(xs, mean, yerr=[lo, hi], fmt=style + "o", ms=3, capsize=2, label=algorithm)
        ax.set_title(f"{targets} targets, degree {degree}")
        ax.set_xlabel("robots")
        ax.set_ylabel("targets covered (min/mean/max)")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _plot_h(rows: list[HRow], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    hs = sorted({r.h for r in rows})
    ratio = [
        sum(r.local_covered for r in rows if r.h == h)
        / max(1, sum(r.optimal_covered for r in rows if r.h == h))
        for h in hs
    ]
    rounds = [max(r.rounds for r in rows if r.h == h) for h in hs]
    share = [sum(r.view_share for r in rows if r.h == h) / sum(r.h == h for r in rows) for h in hs]
    fig, (a, b) = plt.subplots(1, 2, figsize=(8, 3.2))
    a.plot(hs, ratio, "o-")
    a.set_xlabel("h")
    a.set_ylabel("local / optimal covered")
    b.plot(hs, rounds, "o-", label="rounds (3h)")
    b.set_xlabel("h")
    b.set_ylabel("rounds")
    twin = b.twinx()
    twin.plot(hs, share, "s--", color="tab:orange", label="view share")
    twin.set_ylabel("robots in view / all")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _print_table(rows: list[CoverRow]) -> None:
    print("source     T  deg  R  algorithm        min   mean    max")
    for s in summarise(rows):
        print(
            f"{s['source']:<9} {s['targets']:>3} {s['degree']:>3} {s['robots']:>3}  "
            f"{s['algorithm']:<15} {s['covered_min']:>4} {float(s['covered_mean']):>6.2f} "
            f"{s['covered_max']:>6}"
        )


def run(args: argparse.Namespace) -> int:
    """Run the experiments; write CSV and PNG files under ``--out``."""
    out: Path = args.out
    sources: tuple[Source, ...] = (
        ("authors", "generated") if args.source == "both" else (args.source,)
    )
    if args.h_values and len(args.h_setting) != 3:  # checked before any long run starts
        print("experiment-tracking: --h-setting needs targets,degree,robots", file=sys.stderr)
        return 2
    try:
        for source in sources:
            if source == "authors" and not (args.data_dir / "t50").is_dir():
                print(f"experiment-tracking: no t50 folder in {args.data_dir}", file=sys.stderr)
                return 2
            cfg = ExperimentConfig(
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
            rows = run_cover(cfg, progress=print)
            if source == "authors":
                rows += authors_reported(cfg)
            write_rows(out / f"fig34_{source}.csv", as_dicts(rows))
            write_rows(out / f"fig34_{source}_summary.csv", summarise(rows))
            _plot_cover(rows, out / f"fig34_{source}.png")
            _print_table(rows)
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
            _plot_h(hrows, out / "h_sweep.png")
            for h in sorted(set(args.h_values)):
                sel = [r for r in hrows if r.h == h]
                loc = sum(r.local_covered for r in sel) / len(sel)
                opt = sum(r.optimal_covered for r in sel) / len(sel)
                share = sum(r.view_share for r in sel) / len(sel)
                print(
                    f"h={h}: rounds {sel[0].rounds}, local {loc:.2f} / optimal {opt:.2f} "
                    f"covered, view share {share:.2f}"
                )
    except (SimError, TrackingError) as exc:
        print(f"experiment-tracking: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"experiment-tracking: cannot write under {out}: {exc.strerror}", file=sys.stderr)
        return 2
    print(f"wrote CSV and PNG files under {out}")
    return 0
