"""Exception hierarchy of the agents package."""

from __future__ import annotations


class AgentError(Exception):
    """Root of every error raised by ``agents``."""


class AgentConfigError(AgentError):
    """An agent's configuration is invalid."""


class AgentRefusedError(AgentError):
    """The coordinator refused this agent process (another world, or its id is taken)."""


class CoordinatorLostError(AgentError):
    """The coordinator went away and did not come back within the agent's deadline."""
