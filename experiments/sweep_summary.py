"""What the sweeps' summaries share: grouping rows by setting, statistics and the text table.

Failed runs (``stopped`` is ``"error"``) are left out of the statistics (:func:`ran`) and
counted by each experiment's summary (:mod:`experiments.allocation_summary`,
:mod:`experiments.teams_summary`).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Iterable, Sequence
from typing import TypeVar

from experiments.sweep_rows import RowLike

__all__ = ["by_setting", "by_variant", "fmt", "mean", "ran", "ratio", "std", "text_table"]


R = TypeVar("R", bound=RowLike)


def ran(rows: Iterable[R]) -> list[R]:
    """The rows of runs that did not fail."""
    return [r for r in rows if r.stopped != "error"]


def mean(values: Sequence[float]) -> float:
    """The mean, NaN for none."""
    return statistics.fmean(values) if values else float("nan")


def std(values: Sequence[float]) -> float:
    """The sample standard deviation, 0 for fewer than two values."""
    return statistics.stdev(values) if len(values) > 1 else 0.0


def ratio(num: Sequence[RowLike], den: Sequence[RowLike], field: str) -> float | None:
    """Mean ``field`` of ``num`` over that of ``den``; None without both or for a zero mean."""
    if not num or not den:
        return None
    d = mean([float(getattr(r, field)) for r in den])
    return mean([float(getattr(r, field)) for r in num]) / d if d > 0 else None


def by_variant(
    rows: Iterable[R], variant: Callable[[R], str]
) -> dict[tuple[str, int, str], list[R]]:
    """Rows per (world, UGVs, variant), in row order."""
    groups: dict[tuple[str, int, str], list[R]] = {}
    for r in rows:
        groups.setdefault((r.world, r.ugvs, variant(r)), []).append(r)
    return groups


def by_setting(
    rows: Iterable[R], variant: Callable[[R], str]
) -> dict[tuple[str, int], dict[str, list[R]]]:
    """Rows per (world, UGVs), then per variant, in row order."""
    groups: dict[tuple[str, int], dict[str, list[R]]] = {}
    for r in rows:
        groups.setdefault((r.world, r.ugvs), {}).setdefault(variant(r), []).append(r)
    return groups


def fmt(value: object) -> str:
    """A table cell: ``-`` for none or NaN, yes/NO, 3 decimals below 10, else 1."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "NO"
    if isinstance(value, float):
        if math.isnan(value):  # no run of that variant ran
            return "-"
        return f"{value:.3f}" if abs(value) < 10 else f"{value:.1f}"
    return str(value)


def text_table(heads: Sequence[str], cells: Sequence[Sequence[str]]) -> list[str]:
    """Left-aligned columns, two spaces apart, as wide as their widest cell."""
    widths = [max(len(h), *(len(r[i]) for r in cells)) for i, h in enumerate(heads)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(heads, widths, strict=True))]
    lines += ["  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)) for r in cells]
    return lines
