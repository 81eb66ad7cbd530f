"""Map fusion throughput, decoding included: cell updates per second.

Target (issue 2): >= 20 million cell updates per second. Each delta is encoded once (as an
agent would send it), then the timed loop decodes it from bytes and fuses it, the way the
coordinator does for every delta it receives. The baseline in the same run is a plain
``np.maximum`` of the same cells into a flat array (the bare cost of the join), so the
ratio says how much the wire format, validation and bookkeeping add.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_args import at_least

from gridmap.replica import MapReplica
from protocol import codec
from protocol.grid import GridGeometry
from protocol.messages import MapDelta


def main() -> None:
    """Print cell updates per second for several delta sizes."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--total-cells", type=at_least(1), default=40_000_000)
    args = parser.parse_args()
    geometry = GridGeometry(width=4000, height=4000, resolution_m=0.05)
    rng = np.random.default_rng(0)
    print(
        f"{'cells/delta':>12} {'fusion+decode [Mcells/s]':>26} {'bare join [Mcells/s]':>22} ratio"
    )
    for size in (1_000, 10_000, 100_000, 1_000_000):
        count = max(1, args.total_cells // size)
        patterns = []
        for _ in range(min(count, 20)):
            idx = np.sort(rng.choice(geometry.size, size=size, replace=False)).astype(np.uint32)
            patterns.append((idx, rng.choice(np.array([0, 100], dtype=np.int8), size=size)))
        payloads = [
            codec.encode(
                MapDelta(
                    agent_id="u1",
                    epoch=1,
                    seq=seq,
                    layer="floor",
                    geometry=geometry,
                    indices=patterns[seq % len(patterns)][0],
                    values=patterns[seq % len(patterns)][1],
                )
            )
            for seq in range(count)
        ]
        fusion = MapReplica(geometry)
        start = time.perf_counter()
        for payload in payloads:
            if fusion.offer(codec.decode(payload, MapDelta)) != "applied":
                raise RuntimeError("a benchmark delta was not applied")
        fused = time.perf_counter() - start
        flat = np.full(geometry.size, -1, dtype=np.int8)
        start = time.perf_counter()
        for i in range(count):
            idx, values = patterns[i % len(patterns)]
            flat[idx] = np.maximum(flat[idx], values)
        bare = time.perf_counter() - start
        rate, bare_rate = count * size / fused / 1e6, count * size / bare / 1e6
        print(f"{size:>12} {rate:>26.1f} {bare_rate:>22.1f} {rate / bare_rate:.2f}")
    print("target: >= 20 Mcells/s for fusion+decode")


if __name__ == "__main__":
    main()
