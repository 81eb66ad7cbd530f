"""The BusPort Protocol: the real bus and the test fake both satisfy it."""

from __future__ import annotations

from protocol.bus import Bus
from protocol.bus_config import BusConfig
from protocol.port import BusPort, Inbox
from tests.protocol.fake_port import FakePort, key_matches


def _as_port(port: BusPort) -> BusPort:
    return port


def test_bus_satisfies_the_port(endpoint: str) -> None:
    """A real session is a BusPort (checked by mypy here) and reports its zid."""
    with Bus(BusConfig(mode="peer", listen=(endpoint,))) as bus:
        assert _as_port(bus).zid == bus.zid and bus.zid


def test_fake_delivers_to_matching_subscriptions_only() -> None:
    """A delivered sample reaches the subscriptions whose key expression matches it."""
    port = _as_port(FakePort())
    inbox = Inbox()
    port.subscribe("tandem/f/agent/*/map", inbox, "map")
    port.subscribe("tandem/f/coord/**", inbox, "coord")
    assert isinstance(port, FakePort)
    assert port.deliver("tandem/f/agent/u1/map", b"x") == 1
    assert port.deliver("tandem/f/agent/u1/pose", b"y") == 0
    assert port.deliver("tandem/f/coord/map/snapshot", b"z") == 1
    got = inbox.drain()
    assert [(e.tag, e.payload) for e in got] == [("map", b"x"), ("coord", b"z")]


def test_key_matching_follows_zenoh_wildcards() -> None:
    """'*' matches exactly one chunk, '**' any number of chunks (none included)."""
    assert key_matches("a/*/c", "a/b/c")
    assert not key_matches("a/*/c", "a/b/b/c")
    assert key_matches("a/**/c", "a/c") and key_matches("a/**/c", "a/b/b/c")
    assert not key_matches("a/b", "a/b/c")
