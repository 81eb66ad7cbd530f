"""Argument types for the benchmarks' command lines.

A count of 0 or a negative time used to run into an empty median or a solver's own error
deep inside a benchmark. With these types argparse rejects it at once, naming the flag:
``bench_teams.py: error: argument --iterations: expected an integer >= 1, got '0'``.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

__all__ = ["at_least", "positive_or_inf", "positive_s"]


def at_least(least: int) -> Callable[[str], int]:
    """An argparse type: an integer >= ``least``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(
                f"expected an integer >= {least}, got {text!r}"
            ) from exc
        if value < least:
            raise argparse.ArgumentTypeError(f"expected an integer >= {least}, got {text!r}")
        return value

    parse.__name__ = f"integer >= {least}"  # argparse names the type in some messages
    return parse


def positive_s(text: str) -> float:
    """An argparse type: a finite number > 0 (a time limit, a length)."""
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from exc
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def positive_or_inf(text: str) -> float:
    """An argparse type: a number > 0, or ``inf`` (no limit)."""
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a number > 0 or inf, got {text!r}") from exc
    if not value > 0:  # NaN fails too
        raise argparse.ArgumentTypeError(f"expected a number > 0 or inf, got {text!r}")
    return value
