"""How a sweep's counts and names are written on a command line: ``2..6``, ``ip,nearest``."""

from __future__ import annotations

from experiments.errors import ExperimentError

__all__ = ["parse_counts", "parse_names"]


def parse_counts(text: str, what: str = "count") -> tuple[int, ...]:
    """``"4"``, ``"2..8"`` (inclusive) or a comma list of those, as sorted distinct ints.

    Raises:
        ExperimentError: not integers or ranges, an empty range (``8..2``), or a value < 1.
    """
    values: set[int] = set()
    for part in (p.strip() for p in text.split(",")):
        lo_text, sep, hi_text = part.partition("..")
        try:
            lo = int(lo_text)
            hi = int(hi_text) if sep else lo
        except ValueError:
            raise ExperimentError(
                f"{what} must be an integer, a range A..B or a comma list of them, got {text!r}"
            ) from None
        if hi < lo:
            raise ExperimentError(
                f"{what} range {part!r} is empty: give the smaller number first ({hi}..{lo})"
            )
        if lo < 1:
            raise ExperimentError(f"{what} must be >= 1, got {lo} in {text!r}")
        values.update(range(lo, hi + 1))
    return tuple(sorted(values))


def parse_names(text: str, what: str) -> tuple[str, ...]:
    """A comma list of names, stripped, in order, each once.

    Raises:
        ExperimentError: no name in ``text``.
    """
    names = tuple(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    if not names:
        raise ExperimentError(f"give at least one {what} (comma-separated), got {text!r}")
    return names
