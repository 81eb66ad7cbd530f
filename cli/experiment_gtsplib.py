"""``tandem-sim experiment gtsplib``: every GTSPLIB file of a folder, heuristic and exact.

Writes ``gtsplib.csv`` under ``--out`` (one row per instance and solver: best known, tour,
gap, time to best, proven or bound) and prints the same table with mean and worst gaps.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cli.common import HelpFormatter, fail
from experiments.data import GTSPLIB_DATA
from experiments.errors import ExperimentError
from experiments.gtsplib import report, run_gtsplib
from experiments.tables import as_dicts, write_rows

__all__ = ["register", "run"]

PROG = "tandem-sim experiment gtsplib"
#: The GTSPLIB files shipped with the package (a repository's tests/data/gtsp is not installed).
DATA = GTSPLIB_DATA


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``gtsplib`` to the ``experiment`` sub-commands."""
    p = subparsers.add_parser(
        "gtsplib",
        help="every GTSPLIB file of a folder with the heuristic and the exact solver",
        description=(
            "Solve every .gtsp file of a folder with the registry's heuristic and exact "
            "solvers; best known values come from a values.csv in the folder."
        ),
        formatter_class=HelpFormatter,
    )
    p.add_argument("folder", type=Path, nargs="?", default=DATA, help="folder of .gtsp files")
    p.add_argument(
        "--out", type=Path, default=Path("out/experiment-gtsplib"), help="folder for the CSV"
    )
    p.add_argument("--time-limit", type=float, default=10.0, help="wall time per solve, s")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run every instance with both solvers; write ``gtsplib.csv`` under ``--out``."""
    out: Path = args.out
    try:
        rows = run_gtsplib(args.folder, args.time_limit, progress=print)
        write_rows(out / "gtsplib.csv", as_dicts(rows))
    except ExperimentError as exc:
        return fail(PROG, exc)
    except OSError as exc:
        return fail(PROG, f"cannot write under {out}: {exc.strerror}")
    print("\n" + report(rows))
    print(f"wrote {out / 'gtsplib.csv'}")
    return 0
