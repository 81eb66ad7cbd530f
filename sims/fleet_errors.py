"""Errors of a fleet run: a scenario that cannot run, a run that did not finish."""

from __future__ import annotations

from sims.errors import SimError

__all__ = ["FleetError", "FleetStoppedError"]


class FleetError(SimError):
    """A fleet run could not start or did not finish."""


class FleetStoppedError(FleetError):
    """The run was stopped (by a signal, say) before the coordinator had a result to give."""
