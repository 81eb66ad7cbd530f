"""Summaries of the allocation experiment: statistics over seeds and the printed table.

Rows are grouped per (world, UGVs, allocator) (:func:`summarise`) and compared per
(world, UGVs) (:func:`compare`): the mean total distance of every allocator and the ratio
``ip / incremental`` that issue 10 asks to be at most 0.90 (Dewan et al. 2013 §VI-B: "the
average distance traveled by an agent reduced by 10-15%"). Failed runs (``stopped`` is
``"error"``) are left out of the means and counted.
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Sequence

from experiments.allocation_rows import RunRow

__all__ = ["TARGET_RATIO", "compare", "report", "summarise"]

#: Issue 10: ip's mean total distance at least 10% below incremental's.
TARGET_RATIO = 0.90


def _ran(rows: Iterable[RunRow]) -> list[RunRow]:
    return [r for r in rows if r.stopped != "error"]


def _mean(values: Sequence[float]) -> float:
    return statistics.fmean(values) if values else float("nan")


def _std(values: Sequence[float]) -> float:
    return statistics.stdev(values) if len(values) > 1 else 0.0


def summarise(rows: Iterable[RunRow]) -> list[dict[str, object]]:
    """Mean and standard deviation over seeds per (world, UGVs, allocator), in row order."""
    groups: dict[tuple[str, int, str], list[RunRow]] = {}
    for r in rows:
        groups.setdefault((r.world, r.ugvs, r.allocator), []).append(r)
    out: list[dict[str, object]] = []
    for (world, ugvs, allocator), grp in groups.items():
        ran = _ran(grp)
        per_agent = [r.distance_per_agent_m for r in ran]
        total = [r.total_distance_m for r in ran]
        elevated = [r.coverage_elevated for r in ran if r.coverage_elevated is not None]
        out.append(
            {
                "world": world,
                "ugvs": ugvs,
                "mavs": grp[0].mavs,
                "agents": grp[0].agents,
                "allocator": allocator,
                "runs": len(grp),
                "failed": len(grp) - len(ran),
                "completed": sum(r.completed for r in ran),
                "total_distance_m_mean": _mean(total),
                "total_distance_m_std": _std(total),
                "distance_per_agent_m_mean": _mean(per_agent),
                "distance_per_agent_m_std": _std(per_agent),
                "iterations_mean": _mean([r.iterations for r in ran]),
                "coverage_floor_min": min(
                    (r.coverage_floor for r in ran if r.coverage_floor is not None),
                    default=None,
                ),
                "coverage_elevated_mean": _mean(elevated) if elevated else None,
                "coverage_elevated_min": min(elevated, default=None),
                "iteration_time_median_s_mean": _mean([r.iteration_time_median_s for r in ran]),
                "planning_time_median_s_mean": _mean([r.planning_time_median_s for r in ran]),
                "allocation_time_median_s_mean": _mean([r.allocation_time_median_s for r in ran]),
                "ip_build_time_median_s_mean": _mean([r.ip_build_time_median_s for r in ran]),
                "ip_solve_time_median_s_mean": _mean([r.ip_solve_time_median_s for r in ran]),
            }
        )
    return out


def _ratio(num: list[RunRow], den: list[RunRow]) -> float | None:
    if not num or not den:
        return None
    d = _mean([r.total_distance_m for r in den])
    return _mean([r.total_distance_m for r in num]) / d if d > 0 else None


def _wins(num: list[RunRow], den: list[RunRow]) -> str:
    """Seeds on which ``num`` drove less than ``den`` (paired by seed), as ``k/n``."""
    by_seed = {r.seed: r.total_distance_m for r in den}
    pairs = [(r.total_distance_m, by_seed[r.seed]) for r in num if r.seed in by_seed]
    return f"{sum(a < b for a, b in pairs)}/{len(pairs)}"


def compare(rows: Iterable[RunRow]) -> list[dict[str, object]]:
    """Per (world, UGVs): every allocator's mean total distance, the ip/incremental ratio
    (``ratio_ip_incremental``; None without both), the seeds ip won, completion, and the
    relaxed ratios of Fig. 4(h)-(i) when those variants ran."""
    groups: dict[tuple[str, int], dict[str, list[RunRow]]] = {}
    for r in rows:
        groups.setdefault((r.world, r.ugvs), {}).setdefault(r.allocator, []).append(r)
    out: list[dict[str, object]] = []
    for (world, ugvs), by_alloc in groups.items():
        ran = {a: _ran(g) for a, g in by_alloc.items()}
        first = next(iter(by_alloc.values()))[0]
        row: dict[str, object] = {"world": world, "ugvs": ugvs, "agents": first.agents}
        for allocator, grp in ran.items():
            row[f"{allocator}_m"] = _mean([r.total_distance_m for r in grp])
        ip, inc = ran.get("ip", []), ran.get("incremental", [])
        ratio = _ratio(ip, inc)
        row["ratio_ip_incremental"] = ratio
        row["ip_wins"] = _wins(ip, inc) if ip and inc else ""
        row["target_met"] = None if ratio is None else ratio <= TARGET_RATIO
        row["all_completed"] = all(r.completed for grp in by_alloc.values() for r in grp)
        if "ip-relaxed" in ran:
            row["ratio_ip_relaxed_ip"] = _ratio(ran["ip-relaxed"], ip)
        if "incremental-relaxed" in ran and "ip-relaxed" in ran:
            row["ratio_ip_incremental_relaxed"] = _ratio(
                ran["ip-relaxed"], ran["incremental-relaxed"]
            )
        out.append(row)
    return out


def _fmt(value: object) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "NO"
    if isinstance(value, float):
        return f"{value:.3f}" if abs(value) < 10 else f"{value:.1f}"
    return str(value)


def report(rows: Sequence[RunRow]) -> str:
    """The comparison table as text, one line per (world, UGVs), with a verdict line."""
    table = compare(rows)
    allocators = list(dict.fromkeys(r.allocator for r in rows))
    cols = ["world", "ugvs", "agents"] + [f"{a}_m" for a in allocators]
    cols += ["ratio_ip_incremental", "ip_wins", "target_met", "all_completed"]
    cols += [c for c in ("ratio_ip_relaxed_ip", "ratio_ip_incremental_relaxed") if c in table[0]]
    cells = [[_fmt(t.get(c)) for c in cols] for t in table]
    heads = [c.removesuffix("_m") + (" [m]" if c.endswith("_m") else "") for c in cols]
    widths = [max(len(h), *(len(r[i]) for r in cells)) for i, h in enumerate(heads)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(heads, widths, strict=True))]
    lines += ["  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)) for r in cells]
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
