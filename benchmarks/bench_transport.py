"""Small-message rate through tandem's adapter vs raw zenoh-python, in the same run.

Target (issue 2): the adapter path >= 50% of raw zenoh-python's rate. Both paths use a
router session and a client session on loopback, reliable delivery with blocking
congestion control, and count a message when the receiving side has it. The adapter path
goes through Bus.publisher and either Bus.stream (a Zenoh channel drained by one consumer
thread: the fast path) or Bus.subscribe + Inbox (a callback that enqueues for an owner loop
that multiplexes many sources); the "codec" variants also encode and decode a Pose. The
runs are interleaved and the median of the repeats is reported, since the machine is shared.
"""

from __future__ import annotations

import argparse
import socket
import statistics
import threading
import time

import zenoh
from bench_args import at_least

from protocol import codec
from protocol.bus import Bus, Inbox
from protocol.bus_config import BusConfig
from protocol.messages import Pose

KEY = "tandem/bench/agent/u1/pose"


def _endpoint() -> str:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{probe.getsockname()[1]}"


def raw_rate(count: int, payload: bytes) -> float:
    """Messages per second with zenoh-python used directly."""
    ep = _endpoint()
    rconf, cconf = zenoh.Config(), zenoh.Config()
    rconf.insert_json5("mode", '"router"')
    rconf.insert_json5("listen/endpoints", f'["{ep}"]')
    rconf.insert_json5("scouting/multicast/enabled", "false")
    cconf.insert_json5("mode", '"client"')
    cconf.insert_json5("connect/endpoints", f'["{ep}"]')
    cconf.insert_json5("scouting/multicast/enabled", "false")
    done = threading.Event()
    received = [0]

    def on_sample(sample: zenoh.Sample) -> None:
        # The least any receiver does: take the payload out of the sample.
        sample.payload.to_bytes()
        received[0] += 1
        if received[0] == count:
            done.set()

    with zenoh.open(rconf) as router, zenoh.open(cconf) as client:
        sub = router.declare_subscriber(KEY, on_sample)
        pub = client.declare_publisher(
            KEY,
            congestion_control=zenoh.CongestionControl.BLOCK,
            reliability=zenoh.Reliability.RELIABLE,
        )
        while not getattr(pub.matching_status, "matching", False):
            time.sleep(0.01)
        start = time.perf_counter()
        for _ in range(count):
            pub.put(payload)
        if not done.wait(60):
            raise RuntimeError(f"raw: only {received[0]} of {count} messages arrived")
        elapsed = time.perf_counter() - start
        sub.undeclare()  # type: ignore[no-untyped-call]  # stub lacks annotations
        pub.undeclare()  # type: ignore[no-untyped-call]  # stub lacks annotations
    return count / elapsed


def adapter_rate(count: int, payload: bytes, *, path: str, with_codec: bool) -> float:
    """Messages per second through Bus (stream or inbox path), optionally with the codec."""
    ep = _endpoint()
    pose = Pose(agent_id="u1", stamp_s=1.0, x_m=1.0, y_m=2.0, yaw_rad=0.5)
    with (
        Bus(BusConfig(mode="router", listen=(ep,))) as router,
        Bus(BusConfig(mode="client", connect=(ep,))) as client,
    ):
        inbox = Inbox(max_per_key=count)  # the rate of the path, not its per-sender cap
        stream = router.stream(KEY) if path == "stream" else None
        if stream is None:
            router.subscribe(KEY, inbox, "pose")
        pub = client.publisher(KEY, "control")
        if not client.wait_matched([pub], 10):
            raise RuntimeError("adapter: no match")
        got = [0]

        def owner() -> None:
            while got[0] < count:
                if stream is not None:
                    _key, data = stream.recv()
                else:
                    envelope = inbox.get(5)
                    if envelope is None:
                        return
                    data = envelope.payload
                if with_codec:
                    codec.decode(data, Pose)
                got[0] += 1

        thread = threading.Thread(target=owner)
        thread.start()
        start = time.perf_counter()
        for _ in range(count):
            pub.put(codec.encode(pose) if with_codec else payload)
        thread.join(60)
        elapsed = time.perf_counter() - start
        if got[0] != count:
            raise RuntimeError(f"adapter: only {got[0]} of {count} messages arrived")
    return count / elapsed


def main() -> None:
    """Print rates and the ratios against raw zenoh-python."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--count", type=at_least(1), default=20000)
    parser.add_argument("--repeat", type=at_least(1), default=5)
    args = parser.parse_args()
    payload = bytes(64)
    variants = {
        "stream": {"path": "stream", "with_codec": False},
        "stream + codec": {"path": "stream", "with_codec": True},
        "inbox": {"path": "inbox", "with_codec": False},
        "inbox + codec": {"path": "inbox", "with_codec": True},
    }
    rates: dict[str, list[float]] = {"raw": [], **{name: [] for name in variants}}
    for _ in range(args.repeat):
        rates["raw"].append(raw_rate(args.count, payload))
        for name, kw in variants.items():
            rates[name].append(adapter_rate(args.count, payload, **kw))  # type: ignore[arg-type]
    raw = statistics.median(rates["raw"])
    print(f"raw zenoh-python (callback) : {raw:10.0f} msg/s")
    for name in variants:
        rate = statistics.median(rates[name])
        print(f"adapter, {name:<19}: {rate:10.0f} msg/s  ratio {rate / raw:.2f}")
    print("target: ratio >= 0.50 (median of", args.repeat, "interleaved repeats)")


if __name__ == "__main__":
    main()
