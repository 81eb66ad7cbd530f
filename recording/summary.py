"""What a recording says about its run, recomputed from the raw bus messages alone."""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np
import numpy.typing as npt

from gridmap.errors import GridMapError
from gridmap.replica import MapReplica
from protocol import codec
from protocol.errors import ProtocolError
from protocol.grid import UNKNOWN, GridGeometry
from protocol.keys import COORD_ID
from protocol.messages import CoordStatus, Layer, MapDelta, Message, Report
from recording.reader import Recording

__all__ = ["final_maps", "recording_summary"]


def _decoded(recording: Recording, rejected: Counter[str]) -> list[tuple[str, Message]]:
    out: list[tuple[str, Message]] = []
    for message in recording.messages:
        try:
            out.append((message.key, codec.decode(message.payload)))
        except ProtocolError as exc:
            rejected[type(exc).__name__] += 1
    return out


def final_maps(
    recording: Recording, *, coordinator_only: bool = False
) -> dict[Layer, tuple[GridGeometry, npt.NDArray[np.int8]]]:
    """Each layer's map at the end of the recording: the join of every recorded delta.

    ``coordinator_only`` keeps the coordinator's broadcasts alone: the fused map as the
    coordinator last sent it.
    """
    replicas: dict[Layer, MapReplica] = {}
    for _, message in _decoded(recording, Counter()):
        if not isinstance(message, MapDelta):
            continue
        if coordinator_only and message.agent_id != COORD_ID:
            continue
        replica = replicas.setdefault(
            message.layer, MapReplica(message.geometry, layer=message.layer)
        )
        try:
            replica.offer(message)
        except GridMapError:
            continue  # another grid on the same layer: not this run's map
    return {layer: (r.geometry, r.cells.copy()) for layer, r in replicas.items()}


def recording_summary(recording: Recording) -> dict[str, Any]:
    """Counts, agents, distances, iterations and map size of a recorded run (JSON-ready)."""
    rejected: Counter[str] = Counter()
    decoded = _decoded(recording, rejected)
    distance: dict[str, float] = {}
    iterations = -1
    done = False
    for _, message in decoded:
        if isinstance(message, Report):
            distance[message.agent_id] = max(
                distance.get(message.agent_id, 0.0), message.total_distance_m
            )
            iterations = max(iterations, message.iteration)
        elif isinstance(message, CoordStatus):
            done = done or message.state == "done"
    maps = final_maps(recording)
    return {
        "file": str(recording.path),
        "duration_s": recording.duration_s,
        "bus_messages": len(recording.messages),
        "topics": recording.counts(),
        "iterations": iterations + 1,
        "coordinator_done": done,
        "total_distance_m": sum(distance.values()),
        "agents": [{"id": a, "distance_m": d} for a, d in sorted(distance.items())],
        "known_cells": {layer: int((cells != UNKNOWN).sum()) for layer, (_, cells) in maps.items()},
        "rejected_messages": dict(rejected),
    }
