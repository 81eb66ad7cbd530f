"""Summaries of the team-mode experiment: statistics over seeds and the comparison table.

Rows are grouped per (world, UGVs, mode) (:func:`summarise`) and compared per (world, UGVs)
(:func:`compare`): each mode's mean total distance and median allocation time per
iteration, and their ratios to ``centralized`` — Dewan et al. 2013 Fig. 5(a), the distance
overhead of teams that cannot share their maps, and Fig. 5(b), computation time. Failed runs
(``stopped`` is ``"error"``) are left out of the means and counted.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from experiments.sweep_summary import by_setting, by_variant, fmt, mean, ran, ratio, std, text_table
from experiments.teams_rows import RunRow

__all__ = ["compare", "report", "summarise"]

BASELINE = "centralized"


def _mode(row: RunRow) -> str:
    return row.mode


def summarise(rows: Iterable[RunRow]) -> list[dict[str, object]]:
    """Mean and standard deviation over seeds per (world, UGVs, mode), in row order."""
    out: list[dict[str, object]] = []
    for (world, ugvs, mode), grp in by_variant(rows, _mode).items():
        ok = ran(grp)
        total = [r.total_distance_m for r in ok]
        alloc = [r.allocation_time_median_s for r in ok]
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
                "failed": len(grp) - len(ok),
                "completed": sum(r.completed for r in ok),
                "total_distance_m_mean": mean(total),
                "total_distance_m_std": std(total),
                "distance_per_agent_m_mean": mean([r.distance_per_agent_m for r in ok]),
                "iterations_mean": mean([r.iterations for r in ok]),
                "coverage_floor_min": min(
                    (r.coverage_floor for r in ok if r.coverage_floor is not None),
                    default=None,
                ),
                "allocation_time_median_s_mean": mean(alloc),
                "allocation_time_median_s_std": std(alloc),
                "planning_time_median_s_mean": mean([r.planning_time_median_s for r in ok]),
                "team_count_mean": mean([r.team_count_mean for r in ok]),
                "team_count_max": max((r.team_count_max for r in ok), default=0),
                "messages_dropped_mean": mean([r.messages_dropped for r in ok]),
            }
        )
    return out


def compare(rows: Iterable[RunRow]) -> list[dict[str, object]]:
    """Per (world, UGVs): each mode's mean total distance (``<mode>_m``), its ratio to
    centralized (``<mode>_distance_ratio``, Fig. 5(a)), its mean median allocation time per
    iteration (``<mode>_alloc_s``), that time's ratio (``<mode>_time_ratio``, Fig. 5(b))
    and the mean number of teams per iteration (``<mode>_team_count``); None where a mode
    (or, for the ratios, centralized) did not run. Every row has the same columns: those
    of the modes of the whole table."""
    all_rows = list(rows)
    modes = list(dict.fromkeys(r.mode for r in all_rows))
    out: list[dict[str, object]] = []
    for (world, ugvs), by_mode in by_setting(all_rows, _mode).items():
        first = next(iter(by_mode.values()))[0]
        done = {m: ran(by_mode.get(m, [])) for m in modes}
        base = done.get(BASELINE, [])
        row: dict[str, object] = {"world": world, "ugvs": ugvs, "agents": first.agents}
        for mode in modes:
            grp = done[mode]
            row[f"{mode}_m"] = mean([r.total_distance_m for r in grp]) if grp else None
        for mode in modes:
            grp = done[mode]
            row[f"{mode}_alloc_s"] = (
                mean([r.allocation_time_median_s for r in grp]) if grp else None
            )
        for mode in modes:
            if mode != BASELINE:
                row[f"{mode}_distance_ratio"] = ratio(done[mode], base, "total_distance_m")
        for mode in modes:
            if mode != BASELINE:
                row[f"{mode}_time_ratio"] = ratio(done[mode], base, "allocation_time_median_s")
        for mode in modes:
            if mode != BASELINE:
                grp = done[mode]
                row[f"{mode}_team_count"] = mean([r.team_count_mean for r in grp]) if grp else None
        row["all_completed"] = all(r.completed for grp in by_mode.values() for r in grp)
        out.append(row)
    return out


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
        [fmt(_ms(t.get(c)) if c.endswith("_alloc_s") else t.get(c)) for c in cols] for t in table
    ]
    lines = text_table(heads, cells)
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
