"""The bus's share of a warehouse iteration, part by part, against the previous code.

Payloads are recorded from the first ``--iterations`` iterations of a 3-UGV exploration of
the ``--cells`` warehouse (``bench_scale.warehouse``): every map delta and broadcast put
on the bus, and the agents' grids between their deltas. Then, old and new alternating
``--repeat`` times (medians; the machine is shared):

* ``put``: one client session puts the recorded agent deltas (and a status-sized message
  between them) to a router session in this process, the fleet's layout, with the map and
  control QoS batched (as in ``protocol.bus.QOS``) or express (the alternative), alone and
  next to a thread running Python (an agent sensing, a coordinator planning): the caller's
  wall and CPU time per put and the time until the router's inbox has the message;
* ``writer``: ``MapWriter.delta``'s change test on the agents' grids, cell-wise (before) or
  word-wise (now), and ``codec.encode`` of the recorded deltas with the arrays copied to
  bytes first (before) or packed from a memoryview (now); the decode of the same payloads;
* ``explore`` (``--explore N``): N iterations of the same exploration, batched vs express.

Outputs are checked equal (same indices, same payload bytes) before anything is timed.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

import msgpack
import numpy as np
import numpy.typing as npt

import protocol.bus as bus_module
from gridmap.map_server import save_map
from gridmap.replica import changed_flat
from protocol import codec
from protocol.bus import Bus, Inbox
from protocol.bus_config import BusConfig
from protocol.grid import UNKNOWN
from protocol.messages import MapDelta
from sims.endpoints import free_loopback_endpoint
from sims.explore import explore
from sims.scenario import ExploreScenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_args import at_least
from bench_scale import warehouse


@contextmanager
def qos_express(express: bool) -> Iterator[None]:
    """Map and control streams express or batched (benchmark-only wiring of ``QOS``)."""
    saved = dict(bus_module.QOS)
    for name in ("map", "control"):
        bus_module.QOS[name] = replace(saved[name], express=express)
    try:
        yield
    finally:
        bus_module.QOS.update(saved)


def scenario(world: Path, iterations: int) -> ExploreScenario:
    """The benchmark's exploration: 3 UGVs, seed 0, capped."""
    return ExploreScenario(world=str(world), ugvs=3, seed=0, max_iterations=iterations)


def record(world: Path, iterations: int) -> list[tuple[str, bytes]]:
    """(key, payload) of every map put of the first ``iterations`` iterations."""
    recorded: list[tuple[str, bytes]] = []
    put = bus_module.Publisher.put

    def recording(self: bus_module.Publisher, payload: bytes) -> None:
        if self.key.endswith("/map"):
            recorded.append((self.key, bytes(payload)))
        put(self, payload)

    bus_module.Publisher.put = recording  # type: ignore[method-assign]
    try:
        explore(scenario(world, iterations))
    finally:
        bus_module.Publisher.put = put  # type: ignore[method-assign]
    return recorded


Grid = npt.NDArray[np.int8]


def grids_between(deltas: list[MapDelta]) -> list[tuple[Grid, Grid]]:
    """(grid as sent before, grid at the next delta) for one sender's deltas."""
    grid = np.full(deltas[0].geometry.size, UNKNOWN, dtype=np.int8)
    pairs = []
    for delta in deltas:
        before = grid.copy()
        grid[delta.indices] = delta.values
        pairs.append((before, grid.copy()))
    return pairs


def cell_wise(new: npt.NDArray[np.int8], old: npt.NDArray[np.int8]) -> npt.NDArray[np.uint32]:
    """The change test before: a grid-sized mask and its scan."""
    return np.flatnonzero(new != old).astype(np.uint32)


def encode_copying(message: MapDelta) -> bytes:
    """``codec.encode`` before: the arrays copied to bytes objects, then packed."""
    body = codec._fields_of(message)  # the codec's own field order and forms
    for name in MapDelta.ARRAY_DTYPES:
        body[name] = bytes(body[name])
    packed: bytes = msgpack.packb([codec.SCHEMA_VERSION, "MapDelta", body])
    return packed


def cpu_over(fn: Callable[[Any], object], items: list[Any], calls: int = 3) -> float:
    """CPU seconds of ``fn`` over every item, per item (process time, ``calls`` rounds)."""
    start = time.process_time()
    for _ in range(calls):
        for item in items:
            fn(item)
    return (time.process_time() - start) / calls / len(items)


def put_costs(payloads: list[bytes], *, express: bool, busy: bool) -> tuple[float, float, float]:
    """Median (wall, CPU, put-to-inbox) seconds per put, client session to router."""
    status = bytes(266)  # an AgentStatus's size
    endpoint = free_loopback_endpoint()
    stop = threading.Event()

    def python_work() -> None:
        total = 0
        while not stop.is_set():
            for i in range(1000):
                total += i

    walls, cpus, arrivals = [], [], []
    with (
        qos_express(express),
        Bus(BusConfig(mode="router", listen=(endpoint,), shared_memory=False)) as router,
        Bus(BusConfig(mode="client", connect=(endpoint,), shared_memory=False)) as client,
    ):
        inbox = Inbox(max_per_key=1 << 20)
        router.subscribe("bench/**", inbox, "bench")
        deltas = client.publisher("bench/agent/map", "map")
        reports = client.publisher("bench/agent/report", "control")
        if not client.wait_matched([deltas, reports], 10):
            raise RuntimeError("the router's subscriber was not matched")
        worker = threading.Thread(target=python_work) if busy else None
        if worker is not None:
            worker.start()
        try:
            for i, payload in enumerate(payloads):
                for publisher, data in ((deltas, payload), (reports, status)):
                    t0, c0 = time.perf_counter(), time.thread_time()
                    publisher.put(data)
                    cpus.append(time.thread_time() - c0)
                    walls.append(time.perf_counter() - t0)
                    if inbox.get(10) is None:
                        raise RuntimeError(f"put {i} did not arrive")
                    arrivals.append(time.perf_counter() - t0)
        finally:
            stop.set()
            if worker is not None:
                worker.join()
    return statistics.median(walls), statistics.median(cpus), statistics.median(arrivals)


def bench_puts(agent_payloads: list[bytes], repeat: int) -> None:
    """Print put costs, batched vs express, alone and next to a Python thread."""
    print("put (client -> router in one process; per put, medians):")
    for busy in (False, True):
        runs: dict[bool, list[tuple[float, float, float]]] = {False: [], True: []}
        for _ in range(repeat):
            for express in (False, True):
                runs[express].append(put_costs(agent_payloads, express=express, busy=busy))
        med = {e: [statistics.median(r[i] for r in runs[e]) for i in range(3)] for e in runs}
        where = "next to a Python thread" if busy else "alone"
        for express in (False, True):
            wall, cpu, arrival = med[express]
            name = "express" if express else "batched"
            print(f"  {where:<24} {name:<8} wall {1e3 * wall:7.3f} ms  CPU {1e3 * cpu:6.3f} ms  "
                  f"put->inbox {1e3 * arrival:7.3f} ms")  # fmt: skip
        print(f"  {where:<24} express/batched wall ratio {med[True][0] / med[False][0]:.3f}, "
              f"put->inbox ratio {med[True][2] / med[False][2]:.3f}")  # fmt: skip


def bench_codec(deltas: list[MapDelta], payloads: list[bytes], repeat: int) -> None:
    """Print the change test, encode and decode, before vs now."""
    pairs = [p for d in _by_sender(deltas).values() for p in grids_between(d)]
    for before, after in pairs:
        if not np.array_equal(changed_flat(after, before), cell_wise(after, before)):
            raise RuntimeError("word-wise and cell-wise change tests differ")
    for delta in deltas:
        if codec.encode(delta) != encode_copying(delta):
            raise RuntimeError("encode from a memoryview gave other bytes")
    parts: dict[str, tuple[Callable[[Any], object], list[Any]]] = {
        "cells": (lambda pair: cell_wise(pair[1], pair[0]), pairs),
        "words": (lambda pair: changed_flat(pair[1], pair[0]), pairs),
        "copy": (encode_copying, deltas),
        "view": (codec.encode, deltas),
        "decode": (lambda payload: codec.decode(payload, MapDelta), payloads),
    }
    times: dict[str, list[float]] = {k: [] for k in parts}
    for _ in range(repeat):
        for name, (fn, items) in parts.items():
            times[name].append(cpu_over(fn, items))
    med = {k: statistics.median(v) for k, v in times.items()}
    cells = np.array([d.indices.size for d in deltas])
    print(f"{len(pairs)} agent deltas ({int(np.median(cells))} cells median, {cells.max()} max) "
          f"on a {deltas[0].geometry.size}-cell grid; {len(deltas)} deltas encoded, "
          f"{sum(map(len, payloads)) / 1e6:.1f} MB; CPU per delta, medians:")  # fmt: skip
    print(f"  change test  cell-wise {1e3 * med['cells']:.3f} ms  word-wise "
          f"{1e3 * med['words']:.3f} ms  ratio {med['words'] / med['cells']:.3f}")  # fmt: skip
    print(f"  encode       copying   {1e3 * med['copy']:.3f} ms  memoryview "
          f"{1e3 * med['view']:.3f} ms  ratio {med['view'] / med['copy']:.3f}")  # fmt: skip
    print(f"  decode (validated MapDelta) {1e3 * med['decode']:.3f} ms")


def _by_sender(deltas: list[MapDelta]) -> dict[str, list[MapDelta]]:
    senders: dict[str, list[MapDelta]] = {}
    for delta in deltas:
        senders.setdefault(delta.agent_id, []).append(delta)
    return senders


def bench_explore(world: Path, iterations: int, repeat: int) -> None:
    """Print capped explorations' wall and iteration medians, batched vs express."""
    runs: dict[bool, list[tuple[float, float, Any]]] = {False: [], True: []}
    for _ in range(repeat):
        for express in (False, True):
            with qos_express(express):
                start = time.perf_counter()
                summary = explore(scenario(world, iterations)).summary()
                wall = time.perf_counter() - start
            key = (summary["iterations"], summary["total_distance_m"])
            runs[express].append((wall, summary["iteration_time_s"]["median"], key))
    if len({r[2] for rs in runs.values() for r in rs}) != 1:
        raise RuntimeError("express and batched explorations gave different results")
    print(f"explore {iterations} iterations (medians of {repeat}, same results both ways):")
    med = {e: (statistics.median(r[0] for r in rs), statistics.median(r[1] for r in rs))
           for e, rs in runs.items()}  # fmt: skip
    for express, (wall, iteration) in med.items():
        print(f"  {'express' if express else 'batched':<8} wall {wall:6.2f} s  iteration "
              f"{1e3 * iteration:6.1f} ms")  # fmt: skip
    print(f"  express/batched wall ratio {med[True][0] / med[False][0]:.3f}, iteration ratio "
          f"{med[True][1] / med[False][1]:.3f}")  # fmt: skip


def main() -> None:
    """Record the payloads, then time each part old vs new."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    parser.add_argument("--cells", type=at_least(1), default=1_700_000, help="warehouse cells")
    parser.add_argument("--iterations", type=at_least(1), default=30, help="iterations recorded")
    parser.add_argument("--repeat", type=at_least(1), default=5, help="interleaved repeats")
    parser.add_argument("--explore", type=at_least(0), default=0,
                        help="also time N-iteration explorations, batched vs express")  # fmt: skip
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="tandem-bench-") as tmp:
        world, _ = save_map(warehouse(args.cells), Path(tmp) / "warehouse")
        recorded = record(world, args.iterations)
        payloads = [p for _, p in recorded]
        deltas = [codec.decode(p, MapDelta) for p in payloads]
        agent_payloads = [p for k, p in recorded if "/agent/" in k]
        sizes = np.array([len(p) for p in payloads])
        print(f"recorded {len(payloads)} map puts: {np.median(sizes):.0f} bytes median, "
              f"{np.percentile(sizes, 90):.0f} p90, {sizes.max()} max")  # fmt: skip
        bench_codec(deltas, payloads, args.repeat)
        bench_puts(agent_payloads, args.repeat)
        if args.explore:
            bench_explore(world, args.explore, args.repeat)


if __name__ == "__main__":
    main()
