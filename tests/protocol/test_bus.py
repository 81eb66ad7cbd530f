"""The Zenoh adapter on loopback: pub/sub, liveliness, queries, configuration."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import pytest

from protocol.bus import Bus, Inbox, zenoh_config
from protocol.bus_config import BusConfig
from protocol.errors import BusError
from protocol.polling import wait_until


def _pair(endpoint: str) -> tuple[BusConfig, BusConfig]:
    return (
        BusConfig(mode="router", listen=(endpoint,)),
        BusConfig(mode="client", connect=(endpoint,)),
    )


def test_publish_reaches_subscriber_once_matched(endpoint: str) -> None:
    """A put after matching arrives, in order, at a wildcard subscriber."""
    router_cfg, client_cfg = _pair(endpoint)
    with Bus(router_cfg) as router, Bus(client_cfg) as client:
        inbox = Inbox()
        router.subscribe("tandem/f/agent/*/map", inbox, "map")
        pub = client.publisher("tandem/f/agent/u1/map", "map")
        assert client.wait_matched([pub], 10)
        for i in range(20):
            pub.put(bytes([i]))
        got = [inbox.get(5) for _ in range(20)]
        assert [e.payload for e in got if e is not None] == [bytes([i]) for i in range(20)]
        assert all(e is not None and e.key == "tandem/f/agent/u1/map" for e in got)


def test_liveliness_join_and_leave(endpoint: str) -> None:
    """A token's owner appears when it opens and disappears when its session closes."""
    router_cfg, client_cfg = _pair(endpoint)
    with Bus(router_cfg) as router:
        inbox = Inbox()
        router.watch_liveliness("tandem/f/alive/agent/*/*", inbox, "alive")
        with Bus(client_cfg) as client:
            client.declare_token(f"tandem/f/alive/agent/u1/{client.zid}")
            joined = inbox.get(10)
            assert joined is not None and joined.kind == "alive"
            assert joined.key.endswith(client.zid)
        left = inbox.get(10)
        assert left is not None and left.kind == "gone"


def test_query_answered_by_owner_loop(endpoint: str) -> None:
    """A queryable's request is answered from the owner thread, not the callback."""
    router_cfg, client_cfg = _pair(endpoint)
    with Bus(router_cfg) as router, Bus(client_cfg) as client:
        inbox = Inbox()
        client.serve("tandem/f/agent/u1/map/resync", inbox, "resync")

        def owner() -> None:
            envelope = inbox.get(10)
            assert envelope is not None and envelope.query is not None
            envelope.query.reply(b"snapshot:" + envelope.query.payload)
            envelope.query.close()

        thread = threading.Thread(target=owner)
        thread.start()
        replies: list[bytes] = []

        def answered() -> bool:
            replies.extend(router.query("tandem/f/agent/u1/map/resync", payload=b"7", timeout_s=2))
            return bool(replies)

        assert wait_until(answered, 10)
        thread.join(10)
        assert replies == [b"snapshot:7"]


def test_config_file_passes_through(tmp_path: Path, endpoint: str) -> None:
    """A Zenoh json5 file is the base configuration; flags override it."""
    conf = tmp_path / "zenoh.json5"
    conf.write_text(json.dumps({"mode": "peer", "listen": {"endpoints": [endpoint]}}))
    zconf = zenoh_config(BusConfig(mode="router", config_file=str(conf), lease_s=2.0))
    assert json.loads(zconf.get_json("mode")) == "router"
    assert json.loads(zconf.get_json("listen/endpoints")) == [endpoint]
    assert json.loads(zconf.get_json("transport/link/tx/lease")) == 2000
    assert json.loads(zconf.get_json("scouting/multicast/enabled")) is False


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"mode": "satellite"}, "mode"),
        ({"connect": ("127.0.0.1:7447",)}, "protocol"),
        ({"lease_s": 0.0}, "lease_s"),
    ],
)
def test_bad_bus_config(kwargs: dict[str, object], match: str) -> None:
    """Invalid modes, endpoints without a protocol and silly leases are refused."""
    with pytest.raises(BusError, match=match):
        BusConfig(**kwargs)  # type: ignore[arg-type]  # deliberately wrong values


def test_missing_config_file() -> None:
    """A --config file that does not exist is a BusError naming the problem."""
    with pytest.raises(BusError, match="invalid Zenoh configuration"):
        zenoh_config(BusConfig(config_file="/nonexistent/zenoh.json5"))


def test_stream_delivers_in_order(endpoint: str) -> None:
    """A Zenoh-channel stream hands samples to its consumer in publication order."""
    router_cfg, client_cfg = _pair(endpoint)
    with Bus(router_cfg) as router, Bus(client_cfg) as client:
        stream = router.stream("tandem/f/agent/*/pose")
        pub = client.publisher("tandem/f/agent/u1/pose", "control")
        assert client.wait_matched([pub], 10)
        for i in range(100):
            pub.put(i.to_bytes(2, "little"))
        got = [stream.recv_within(5) for _ in range(100)]
        assert [int.from_bytes(g[1], "little") for g in got if g is not None] == list(range(100))
        assert stream.try_recv() is None


def test_ring_stream_keeps_the_newest(endpoint: str) -> None:
    """A ring stream that its consumer did not drain keeps only the newest samples."""
    router_cfg, client_cfg = _pair(endpoint)
    with Bus(router_cfg) as router, Bus(client_cfg) as client:
        ring = router.stream("tandem/f/agent/*/pose", capacity=4, latest_only=True)
        witness = router.stream("tandem/f/agent/*/pose")
        pub = client.publisher("tandem/f/agent/u1/pose", "control")
        assert client.wait_matched([pub], 10)
        for i in range(50):
            pub.put(i.to_bytes(2, "little"))
        # The FIFO witness proves all 50 reached this session before the ring is read.
        assert all(witness.recv_within(5) is not None for _ in range(50))
        kept = []
        while (item := ring.try_recv()) is not None:
            kept.append(int.from_bytes(item[1], "little"))
        assert kept == [46, 47, 48, 49]


def test_query_on_a_closed_session_is_a_bus_error(endpoint: str) -> None:
    """A query Zenoh refuses (closed session) raises BusError, not zenoh.ZError."""
    bus = Bus(BusConfig(mode="router", listen=(endpoint,)))
    bus.close()
    with pytest.raises(BusError, match="query"):
        bus.query("tandem/f/agent/u1/map/resync", timeout_s=0.1)


def test_put_on_a_closed_session_is_a_bus_error(endpoint: str) -> None:
    """Publishing after the session closed raises BusError, not a raw Zenoh error."""
    bus = Bus(BusConfig(mode="peer", listen=(endpoint,)))
    pub = bus.publisher("tandem/f/agent/u1/pose", "pose")
    bus.close()
    with pytest.raises(BusError, match="cannot publish"):
        pub.put(b"x")


def test_large_deltas_and_control_arrive_whole_and_in_order(endpoint: str) -> None:
    """Map deltas larger than a Zenoh batch, interleaved with control messages, arrive intact
    and in order on each key."""
    router_cfg, client_cfg = _pair(endpoint)
    with Bus(router_cfg) as router, Bus(client_cfg) as client:
        inbox = Inbox()
        router.subscribe("tandem/f/agent/u1/*", inbox, "agent")
        deltas = client.publisher("tandem/f/agent/u1/map", "map")
        reports = client.publisher("tandem/f/agent/u1/report", "control")
        assert client.wait_matched([deltas, reports], 10)
        sent: dict[str, list[bytes]] = {"map": [], "report": []}
        for i in range(8):
            big = bytes([i]) * (150_000 + i)  # fragmented: more than one 64 KiB batch
            small = bytes([i]) * 40
            deltas.put(big)
            reports.put(small)
            sent["map"].append(big)
            sent["report"].append(small)
        got: dict[str, list[bytes]] = {"map": [], "report": []}
        for _ in range(16):
            envelope = inbox.get(10)
            assert envelope is not None
            got[envelope.key.rsplit("/", 1)[1]].append(envelope.payload)
        assert got == sent
