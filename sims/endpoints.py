"""Loopback endpoints for fleets that run in one process or on one host."""

from __future__ import annotations

import socket

__all__ = ["free_loopback_endpoint"]


def free_loopback_endpoint() -> str:
    """A loopback TCP endpoint on a port that was free a moment ago."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    return f"tcp/127.0.0.1:{port}"
