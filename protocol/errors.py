"""The protocol package's exception hierarchy.

Every error raised for bad input from the wire derives from :class:`ProtocolError`, so a
receiving loop can reject a message with one ``except`` clause, count it by its class name
and keep running.
"""

from __future__ import annotations


class ProtocolError(Exception):
    """Root of every error the protocol package raises."""


class DecodeError(ProtocolError):
    """The payload is not a msgpack envelope (truncated, garbage, wrong container)."""


class SchemaVersionError(ProtocolError):
    """The envelope was written with a schema version this build does not read."""


class UnknownMessageError(ProtocolError):
    """The envelope names a message type this build does not know."""


class FieldError(ProtocolError):
    """A field is missing, has the wrong type, or holds an invalid value (NaN pose...)."""


class OversizedError(ProtocolError):
    """A message is larger than the limit its stream allows."""


class AuthorityError(ProtocolError):
    """An assignment from a planner that no longer has authority over its agent.

    An agent takes orders from the highest (planner epoch, issuer) it has accepted; see
    :mod:`agents.authority`. The two subclasses say which rule the order broke.
    """


class StaleEpochError(AuthorityError):
    """An assignment of an older planner epoch than one already accepted (a stale leader)."""


class ConflictingIssuerError(AuthorityError):
    """An assignment of the accepted planner epoch, but from another issuer."""


class KeyExprError(ProtocolError):
    """A key expression does not follow tandem's key layout, or an id is not one chunk."""


class BusError(ProtocolError):
    """The Zenoh session could not be opened or configured, or refused an operation."""


class ConnectInterruptedError(BusError):
    """A client was told to stop (a signal, say) while it waited for its router."""
