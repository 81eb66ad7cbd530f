"""Summaries of the team-mode experiment: statistics over seeds and the comparison table.

Rows are grouped per (world, UGVs, mode) (:func:`summarise`) and compared per (world, UGVs)
(:func:`compare`): each mode's mean total distance and median allocation time per
iteration, and their ratios to ``centralized`` — Dewan et al. 2013 Fig. 5(a), the distance
overhead of teams that cannot share their maps, and Fig. 5(b), computation time. Failed runs
(``stopped`` is ``"error"``) are left out of the means and counted.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Sequence

from experiments.teams_rows import RunRow

__all__ = ["compare", "report", "summarise"]

BASELINE = "centralized"


def _ran(rows: Iterable[RunRow]) -> list[RunRow]:
    return [r for r in rows if r.stopped != "error"]


def _mean(values: Sequence[float]) -> float:
    return statistics.fmean(values) if values else float("nan")


def _std(values: Sequence[float]) -> float:
    return statistics.stdev(values) if len(values) > 1 else 0.0


def summarise(rows: Iterable[RunRow]) -> list[dict[str, object]]:
    """Mean and standard deviation over seeds per (world, UGVs, mode), in row order."""
    groups: dict[tuple[str, int, str], list[RunRow]] = {}
    for r in rows:
        groups.setdefault((r.world, r.ugvs, r.mode), []).append(r)
    out: list[dict[str, object]] = []
    for (world, ugvs, mode), grp in groups.items():
        ran = _ran(grp)
        total = [r.total_distance_m for r in ran]
        alloc = [r.allocation_time_median_s for r in ran]
        out.append(
            {
                "world": world,
                "ugvs": ugvs,
                "mavs": grp[0].mavs,
                "agents": grp[0].agents,
                "mode": mode,
                "teams": grp[0].teams,
                "comm": grp[0].comm,
                "runs": len(grp),
                "failed": len(grp) - len(ran),
                "completed": sum(r.completed for r in ran),
                "total_distance_m_mean": _mean(total),
                "total_distance_m_std": _std(total),
                "distance_per_agent_m_mean": _mean([r.distance_per_agent_m for r in ran]),
                "iterations_mean": _mean([r.iterations for r in ran]),
                "coverage_floor_min": min(
                    (r.coverage_floor for r in ran if r.coverage_floor is not None),
                    default=None,
                ),
                "allocation_time_median_s_mean": _mean(alloc),
                "allocation_time_median_s_std": _std(alloc),
                "planning_time_median_s_mean": _mean([r.planning_time_median_s for r in ran]),
                "team_count_mean": _mean([r.team_count_mean for r in ran]),
                "team_count_max": max((r.team_count_max for r in ran), default=0),
                "messages_dropped_mean": _mean([r.messages_dropped for r in ran]),
            }
        )
    return out


def _ratio(num: list[RunRow], den: list[RunRow], field: str) -> float | None:
    if not num or not den:
        return None
    d = _mean([float(getattr(r, field)) for r in den])
    return _mean([float(getattr(r, field)) for r in num]) / d if d > 0 else None


def compare(rows: Iterable[RunRow]) -> list[dict[str, object]]:
    """Per (world, UGVs): each mode's mean total distance (``<mode>_m``), its ratio to
    centralized (``<mode>_distance_ratio``, Fig. 5(a)), its mean median allocation time per
    iteration (``<mode>_alloc_s``), that time's ratio (``<mode>_time_ratio``, Fig. 5(b))
    and the mean number of teams per iteration (``<mode>_team_count``); None where a mode
    (or, for the ratios, centralized) did not run. Every row has the same columns: those
    of the modes of the whole table."""
    all_rows = list(rows)
    modes = list(dict.fromkeys(r.mode for r in all_rows))
    groups: dict[tuple[str, int], dict[str, list[RunRow]]] = {}
    for r in all_rows:
        groups.setdefault((r.world, r.ugvs), {}).setdefault(r.mode, []).append(r)
    out: list[dict[str, object]] = []
    for (world, ugvs), by_mode in groups.items():
        first = next(iter(by_mode.values()))[0]
        ran = {m: _ran(by_mode.get(m, [])) for m in modes}
        base = ran.get(BASELINE, [])
        row: dict[str, object] = {"world": world, "ugvs": ugvs, "agents": first.agents}
        for mode in modes:
            grp = ran[mode]
            row[f"{mode}_m"] = _mean([r.total_distance_m for r in grp]) if grp else None
        for mode in modes:
            grp = ran[mode]
            row[f"{mode}_alloc_s"] = (
                _mean([r.allocation_time_median_s for r in grp]) if grp else None
            )
        for mode in modes:
            if mode != BASELINE:
                row[f"{mode}_distance_ratio"] = _ratio(ran[mode], base, "total_distance_m")
        for mode in modes:
            if mode != BASELINE:
                row[f"{mode}_time_ratio"] = _ratio(ran[mode], base, "allocation_time_median_s")
        for mode in modes:
            if mode != BASELINE:
                grp = ran[mode]
                row[f"{mode}_team_count"] = _mean([r.team_count_mean for r in grp]) if grp else None
        row["all_completed"] = all(r.completed for grp in by_mode.values() for r in grp)
        out.append(row)
    return out


def _fmt(value: object) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "NO"
    if isinstance(value, float):
        if math.isnan(value):  # no run of that mode ran
            return "-"
        return f"{value:.3f}" if abs(value) < 10 else f"{value:.1f}"
    return str(value)


def _ms(value: object) -> object:
    return value * 1000.0 if isinstance(value, float) else value


def report(rows: Sequence[RunRow]) -> str:
    """The comparison table as text, one line per (world, UGVs), with notes below."""
    table = compare(rows)
    if not table:
        return "no runs"
    cols = list(table[0])
    heads = []
    for c in cols:
        if c.endswith("_m"):
            heads.append(c.removesuffix("_m") + " [m]")
        elif c.endswith("_alloc_s"):
            heads.append(c.removesuffix("_alloc_s") + " alloc [ms]")
        else:
            heads.append(
                c.replace("_distance_ratio", " dist/c")
                .replace("_time_ratio", " time/c")
                .replace("_team_count", " teams")
            )
    cells = [
        [_fmt(_ms(t.get(c)) if c.endswith("_alloc_s") else t.get(c)) for c in cols] for t in table
    ]
    widths = [max(len(h), *(len(r[i]) for r in cells)) for i, h in enumerate(heads)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(heads, widths, strict=True))]
    lines += ["  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)) for r in cells]
    lines.append(
        "mean over seeds of the total distance and of the median allocation time (IP build + "
        "solve, summed over teams) per iteration; dist/c and time/c: ratio to centralized "
        "(Dewan et al. 2013 Fig. 5(a), (b))"
    )
    failed = [r for r in rows if r.stopped == "error"]
    if failed:
        lines.append(
            f"{len(failed)} run(s) failed: "
            + ", ".join(f"{r.world}/{r.ugvs}/{r.mode}/seed {r.seed}: {r.error}" for r in failed[:4])
        )
    incomplete = [r for r in rows if not r.completed and r.stopped != "error"]
    if incomplete:
        lines.append(
            f"{len(incomplete)} run(s) not completed: "
            + ", ".join(
                f"{r.world}/{r.ugvs}/{r.mode}/seed {r.seed} ({r.stopped})" for r in incomplete[:8]
            )
            + (" ..." if len(incomplete) > 8 else "")
        )
    return "\n".join(lines)
