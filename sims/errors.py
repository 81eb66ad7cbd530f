"""Exception hierarchy of the simulation package."""

from __future__ import annotations


class SimError(Exception):
    """Root of every error raised by ``sims``."""


class SensorError(SimError):
    """A simulated sensor was given an invalid configuration or pose."""


class MotionError(SimError):
    """A simulated motion request (path, speed, step) is invalid."""


class TrackingRunError(SimError):
    """A tracking scenario, experiment or peer-to-peer run is misconfigured or failed."""
