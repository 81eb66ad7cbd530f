"""Exception hierarchy of the grid-map package."""

from __future__ import annotations


class GridMapError(Exception):
    """Root of every error raised by ``gridmap``."""


class MapError(GridMapError):
    """A map file (YAML or image) or a map array is missing or malformed."""


class PlanningError(GridMapError):
    """A grid planner was given invalid input (shape, cell off the grid, bad radius)."""


class MapMismatchError(GridMapError):
    """A delta that is well formed on the wire but cannot apply to this map."""
