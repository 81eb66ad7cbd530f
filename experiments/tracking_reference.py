"""The authors' reported results that the Fig. 3.4 experiment is compared with.

``t50_results.csv`` beside the authors' ``t50`` benchmark (experiments/data/sata/SOURCES.md)
reports, per instance, the targets covered by their CPLEX optimum of Eq. 3.1-3.2
(``optimal_covered``) and by their local algorithm with h = 2 (``local_covered``), and the
CPLEX solve time on their machine (``cplex_time_s``). They become :class:`CoverRow` rows of
algorithms ``authors-optimal`` and ``authors-local``. Where the authors report nothing -- the
local algorithm's solve time, the rounds of either -- the value is NaN, never 0 or a number
we computed, so a reported row never reads like a measurement.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from experiments.errors import ExperimentError
from experiments.tracking import CoverRow, ExperimentConfig

__all__ = ["RESULTS_FILE", "authors_reported", "check_authors_data"]

#: The authors' results, in the folder that holds ``t50``.
RESULTS_FILE = "t50_results.csv"


def check_authors_data(data_dir: Path) -> None:
    """Fail before a long run if ``data_dir`` lacks the benchmark or the authors' results.

    Raises:
        ExperimentError: no ``t50`` folder or no results file in ``data_dir``.
    """
    if not (data_dir / "t50").is_dir():
        raise ExperimentError(f"no t50 folder in {data_dir}")
    if not (data_dir / RESULTS_FILE).is_file():
        raise ExperimentError(f"no {RESULTS_FILE} in {data_dir}")


def authors_reported(cfg: ExperimentConfig) -> list[CoverRow]:
    """The authors' rows for ``cfg``'s settings and first ``cfg.instances`` instances.

    Raises:
        ExperimentError: no ``data_dir``, or the results file is missing or malformed.
    """
    if cfg.data_dir is None:
        raise ExperimentError("the authors' results need data_dir (the folder holding t50)")
    path = cfg.data_dir / RESULTS_FILE
    want = {(t, d, r) for t in cfg.targets for d in cfg.degrees for r in cfg.robots}
    rows: list[CoverRow] = []
    try:
        with open(path, encoding="utf-8") as fh:
            for line, rec in enumerate(csv.DictReader(fh), start=2):
                try:
                    key = (int(rec["targets"]), int(rec["degree"]), int(rec["robots"]))
                    k = int(rec["instance_index"])
                    optimal, local = int(rec["optimal_covered"]), int(rec["local_covered"])
                    cplex_s = float(rec["cplex_time_s"])
                except (KeyError, TypeError, ValueError) as exc:
                    raise ExperimentError(f"{path}: line {line} is malformed ({exc})") from exc
                if key not in want or k > cfg.instances:
                    continue
                for name, covered, time_s in (
                    ("authors-optimal", optimal, cplex_s),
                    ("authors-local", local, math.nan),
                ):
                    rows.append(
                        CoverRow(
                            source=cfg.source,
                            targets=key[0],
                            degree=key[1],
                            robots=key[2],
                            instance=k,
                            algorithm=name,
                            covered=covered,
                            solve_time_s=time_s,
                            rounds=math.nan,
                        )
                    )
    except OSError as exc:
        raise ExperimentError(f"cannot read {path}: {exc.strerror}") from exc
    return rows
