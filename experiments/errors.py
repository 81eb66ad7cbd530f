"""Exception hierarchy of the experiments package."""

from __future__ import annotations


class ExperimentError(Exception):
    """Root of every error raised by ``experiments``: a bad sweep, an empty table."""
