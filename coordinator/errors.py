"""Exception hierarchy of the coordinator package."""

from __future__ import annotations


class CoordinatorError(Exception):
    """Root of every error raised by ``coordinator``."""


class FrontierError(CoordinatorError):
    """Frontier extraction was given invalid input (shapes, sizes, spacing)."""


class WatchmanError(CoordinatorError):
    """A watchman (inspection) problem is invalid: bad geometry, unseen target, bad depot."""


class ProblemFileError(WatchmanError):
    """A watchman problem file or GTSPLIB file is missing, truncated or malformed."""
