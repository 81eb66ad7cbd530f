"""Summaries of the watchman experiment: statistics over seeds and the printed tables.

Fig. 2.3 rows are grouped per (sweep, robots, targets) and Table 2.1 rows per method; each
group gets mean/min/max and counts of proven optima. :func:`sweep_report` and
:func:`table_report` are the text tables the command prints next to the thesis's numbers
(``watchman_reference``).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Sequence

from experiments.watchman import MethodRow, SweepRow
from experiments.watchman_reference import (
    THESIS_TABLE_2_1,
    counterpart_label,
    counterpart_time_s,
)

__all__ = ["summarise_sweeps", "summarise_table", "sweep_report", "table_report"]


def _stats(prefix: str, values: Sequence[float]) -> dict[str, float]:
    return {
        f"{prefix}_mean": statistics.fmean(values),
        f"{prefix}_min": min(values),
        f"{prefix}_max": max(values),
    }


def summarise_sweeps(rows: Iterable[SweepRow]) -> list[dict[str, object]]:
    """Mean, min and max over seeds per (sweep, robots, targets)."""
    groups: dict[tuple[str, int, int], list[SweepRow]] = {}
    for r in rows:
        groups.setdefault((r.sweep, r.robots, r.targets), []).append(r)
    out: list[dict[str, object]] = []
    for (sweep, m, k), grp in groups.items():
        row: dict[str, object] = {"sweep": sweep, "robots": m, "targets": k, "trials": len(grp)}
        row.update(_stats("exact_cost", [r.exact_cost for r in grp]))
        row.update(_stats("exact_time_s", [r.exact_time_s for r in grp]))
        row.update(_stats("heuristic_cost", [r.heuristic_cost for r in grp]))
        row["exact_proven"] = sum(r.exact_proven for r in grp)
        row["heuristic_optimal"] = sum(
            r.heuristic_cost <= r.exact_cost * (1 + 1e-6) for r in grp if r.exact_proven
        )
        out.append(row)
    return out


def summarise_table(rows: Iterable[MethodRow]) -> list[dict[str, object]]:
    """Per method: time mean/min/max, proven count, worst excess over the exact optimum,
    and the thesis's counterpart (its time NaN where the thesis has none)."""
    rows = list(rows)
    best = {r.seed: r.cost for r in rows if r.method == "exact-milp" and r.proven_optimal}
    groups: dict[str, list[MethodRow]] = {}
    for r in rows:
        groups.setdefault(r.method, []).append(r)
    out: list[dict[str, object]] = []
    for method, grp in groups.items():
        row: dict[str, object] = {"method": method, "trials": len(grp)}
        row.update(_stats("nodes", [float(r.nodes) for r in grp]))
        row.update(_stats("time_s", [r.time_s for r in grp]))
        row.update(_stats("cost", [r.cost for r in grp]))
        row["proven"] = sum(r.proven_optimal for r in grp)
        excess = [r.cost / best[r.seed] - 1 for r in grp if r.seed in best and best[r.seed] > 0]
        row["max_excess_over_optimum"] = max(excess) if excess else math.nan
        row["thesis_counterpart"] = counterpart_label(method)
        row["thesis_time_s"] = counterpart_time_s(method)
        out.append(row)
    return out


def _f(value: object, digits: int = 3) -> str:
    return f"{float(str(value)):.{digits}f}"


def sweep_report(rows: Sequence[SweepRow]) -> str:
    """Fig. 2.3 as a text table (the thesis plots it only, so there is nothing beside it)."""
    lines = [
        "Fig. 2.3 (thesis: plotted only, no numbers in the text; 10 targets for (a),",
        "3 robots for (b), times of Noon-Bean + Concorde (BFS); ours: exact MILP times)",
        "sweep    m  |X| runs  exact length mean [min-max]   time (s) [min-max]   proven  heur=opt",
    ]
    for s in summarise_sweeps(rows):
        lines.append(
            f"{s['sweep']:<7} {s['robots']:>2} {s['targets']:>4} {s['trials']:>4}  "
            f"{_f(s['exact_cost_mean']):>7} [{_f(s['exact_cost_min'])}-{_f(s['exact_cost_max'])}]"
            f"   {_f(s['exact_time_s_mean'], 2):>6} [{_f(s['exact_time_s_min'], 2)}-"
            f"{_f(s['exact_time_s_max'], 2)}]   {s['exact_proven']}/{s['trials']}"
            f"   {s['heuristic_optimal']}/{s['exact_proven']}"
        )
    return "\n".join(lines)


def table_report(rows: Sequence[MethodRow]) -> str:
    """Table 2.1 as a text table, with the thesis's times."""
    r0 = rows[0]
    thesis = [f"{t.label}: {t.time_s:g} s" for t in THESIS_TABLE_2_1]
    lines = [
        f"Table 2.1 (|V| = {r0.viewpoints}, |X| = {r0.targets}, {r0.robots} robot(s))",
        "thesis Table 2.1: " + "; ".join(thesis),
        "method             runs nodes  time s mean [min-max]   proven  worst excess  thesis row",
    ]
    for s in summarise_table(rows):
        excess = float(str(s["max_excess_over_optimum"]))
        shown = "n/a" if math.isnan(excess) else f"{100 * excess:.2f}%"
        lines.append(
            f"{s['method']:<18} {s['trials']:>3} {_f(s['nodes_mean'], 0):>5}   "
            f"{_f(s['time_s_mean'], 2):>6} "
            f"[{_f(s['time_s_min'], 2)}-{_f(s['time_s_max'], 2)}]   "
            f"{s['proven']}/{s['trials']}     {shown:>7}     {s['thesis_counterpart']}"
        )
    return "\n".join(lines)
