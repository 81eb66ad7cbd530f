"""Summaries of the allocation experiment: statistics over seeds and the printed table.

Rows are grouped per (world, UGVs, allocator) (:func:`summarise`) and compared per
(world, UGVs) (:func:`compare`): the mean total distance of every allocator and the ratio
``ip / incremental`` that issue 10 asks to be at most 0.90 (Dewan et al. 2013 §VI-B: "the
average distance traveled by an agent reduced by 10-15%"). Failed runs (``stopped`` is
``"error"``) are left out of the means and counted.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from experiments.allocation_rows import RunRow
from experiments.sweep_summary import by_setting, by_variant, fmt, mean, ran, ratio, std, text_table

__all__ = ["TARGET_RATIO", "compare", "report", "summarise"]

#: Issue 10: ip's mean total distance at least 10% below incremental's.
TARGET_RATIO = 0.90
_DISTANCE = "total_distance_m"


def _allocator(row: RunRow) -> str:
    return row.allocator


def summarise(rows: Iterable[RunRow]) -> list[dict[str, object]]:
    """Mean and standard deviation over seeds per (world, UGVs, allocator), in row order."""
    out: list[dict[str, object]] = []
    for (world, ugvs, allocator), grp in by_variant(rows, _allocator).items():
        ok = ran(grp)
        per_agent = [r.distance_per_agent_m for r in ok]
        total = [r.total_distance_m for r in ok]
        elevated = [r.coverage_elevated for r in ok if r.coverage_elevated is not None]
        out.append(
            {
                "world": world,
                "ugvs": ugvs,
                "mavs": grp[0].mavs,
                "agents": grp[0].agents,
                "allocator": allocator,
                "runs": len(grp),
                "failed": len(grp) - len(ok),
                "completed": sum(r.completed for r in ok),
                "total_distance_m_mean": mean(total),
                "total_distance_m_std": std(total),
                "distance_per_agent_m_mean": mean(per_agent),
                "distance_per_agent_m_std": std(per_agent),
                "iterations_mean": mean([r.iterations for r in ok]),
                "coverage_floor_min": min(
                    (r.coverage_floor for r in ok if r.coverage_floor is not None),
                    default=None,
                ),
                "coverage_elevated_mean": mean(elevated) if elevated else None,
                "coverage_elevated_min": min(elevated, default=None),
                "iteration_time_median_s_mean": mean([r.iteration_time_median_s for r in ok]),
                "planning_time_median_s_mean": mean([r.planning_time_median_s for r in ok]),
                "allocation_time_median_s_mean": mean([r.allocation_time_median_s for r in ok]),
                "ip_build_time_median_s_mean": mean([r.ip_build_time_median_s for r in ok]),
                "ip_solve_time_median_s_mean": mean([r.ip_solve_time_median_s for r in ok]),
            }
        )
    return out


def _wins(num: list[RunRow], den: list[RunRow]) -> str:
    """Seeds on which ``num`` drove less than ``den`` (paired by seed), as ``k/n``."""
    by_seed = {r.seed: r.total_distance_m for r in den}
    pairs = [(r.total_distance_m, by_seed[r.seed]) for r in num if r.seed in by_seed]
    return f"{sum(a < b for a, b in pairs)}/{len(pairs)}"


def compare(rows: Iterable[RunRow]) -> list[dict[str, object]]:
    """Per (world, UGVs): every allocator's mean total distance, the ip/incremental ratio
    (``ratio_ip_incremental``; None without both), the seeds ip won, completion, and the
    relaxed ratios of Fig. 4(h)-(i) when those variants ran."""
    out: list[dict[str, object]] = []
    for (world, ugvs), by_alloc in by_setting(rows, _allocator).items():
        done = {a: ran(g) for a, g in by_alloc.items()}
        first = next(iter(by_alloc.values()))[0]
        row: dict[str, object] = {"world": world, "ugvs": ugvs, "agents": first.agents}
        for allocator, grp in done.items():
            row[f"{allocator}_m"] = mean([r.total_distance_m for r in grp])
        ip, inc = done.get("ip", []), done.get("incremental", [])
        ip_ratio = ratio(ip, inc, _DISTANCE)
        row["ratio_ip_incremental"] = ip_ratio
        row["ip_wins"] = _wins(ip, inc) if ip and inc else ""
        row["target_met"] = None if ip_ratio is None else ip_ratio <= TARGET_RATIO
        row["all_completed"] = all(r.completed for grp in by_alloc.values() for r in grp)
        if "ip-relaxed" in done:
            row["ratio_ip_relaxed_ip"] = ratio(done["ip-relaxed"], ip, _DISTANCE)
        if "incremental-relaxed" in done and "ip-relaxed" in done:
            row["ratio_ip_incremental_relaxed"] = ratio(
                done["ip-relaxed"], done["incremental-relaxed"], _DISTANCE
            )
        out.append(row)
    return out


def report(rows: Sequence[RunRow]) -> str:
    """The comparison table as text, one line per (world, UGVs), with a verdict line."""
    table = compare(rows)
    allocators = list(dict.fromkeys(r.allocator for r in rows))
    cols = ["world", "ugvs", "agents"] + [f"{a}_m" for a in allocators]
    cols += ["ratio_ip_incremental", "ip_wins", "target_met", "all_completed"]
    cols += [c for c in ("ratio_ip_relaxed_ip", "ratio_ip_incremental_relaxed") if c in table[0]]
    cells = [[fmt(t.get(c)) for c in cols] for t in table]
    heads = [c.removesuffix("_m") + (" [m]" if c.endswith("_m") else "") for c in cols]
    lines = text_table(heads, cells)
    lines.append(
        f"mean total distance per allocator over seeds; target: ip / incremental <= "
        f"{TARGET_RATIO:.2f} (ip_wins: seeds where ip drove less)"
    )
    ratios = [t for t in table if t["ratio_ip_incremental"] is not None]
    missed = [t for t in ratios if not t["target_met"]]
    if ratios:
        lines.append(
            f"target met in {len(ratios) - len(missed)}/{len(ratios)} settings"
            + (
                "; not met: " + ", ".join(f"{t['world']} x{t['ugvs']} UGV" for t in missed)
                if missed
                else ""
            )
        )
    incomplete = [r for r in rows if not r.completed]
    if incomplete:
        lines.append(
            f"{len(incomplete)} run(s) not completed: "
            + ", ".join(f"{r.world}/{r.ugvs}/{r.allocator}/seed {r.seed}" for r in incomplete[:8])
            + (" ..." if len(incomplete) > 8 else "")
        )
    return "\n".join(lines)
