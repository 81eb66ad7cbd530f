"""Topic names of a recording and how a bus key maps to its QoS on replay.

Raw bus messages keep their Zenoh key as MCAP topic (``tandem/<fleet>/...``; a key never
starts with '/'), message encoding ``msgpack`` and channel metadata ``tandem=bus``. The
derived visual channels use Foxglove's well-known schemas on topics that start with '/'.
"""

from __future__ import annotations

from typing import Final

from protocol.keys import ROOT
from protocol.port import QosClass

__all__ = [
    "BUS_ENCODING",
    "BUS_METADATA",
    "BUS_SCHEMA",
    "DERIVED_TOPICS",
    "RESYNC_SUFFIX",
    "TOPIC_AGENTS",
    "TOPIC_ASSIGNMENTS",
    "TOPIC_FOV",
    "TOPIC_FRONTIERS",
    "TOPIC_MAP",
    "TOPIC_PATHS",
    "TOPIC_PLANS",
    "TOPIC_PRESENCE",
    "TOPIC_ROUTES",
    "TOPIC_RUN",
    "TOPIC_TARGETS",
    "TOPIC_VIEWPOINTS",
    "is_bus_topic",
    "pose_topic",
    "qos_of_key",
    "replay_key",
]

#: Message encoding of raw bus channels (tandem's codec: protocol/codec.py).
BUS_ENCODING: Final = "msgpack"
#: Schema name of raw bus channels: one key may carry several message types (the
#: coordinator's status carries CoordStatus and Refusal), each payload names its own.
BUS_SCHEMA: Final = "tandem.bus"
#: Channel metadata that marks a raw bus channel (what replay publishes).
BUS_METADATA: Final = "tandem"
#: A snapshot the recorder fetched by a resync query (to fill a gap it saw in an agent's
#: deltas) is recorded on the queryable's key, ``.../map/resync``; replay puts it on the map key.
RESYNC_SUFFIX: Final = "/resync"

TOPIC_MAP: Final = "/map"  # + "/floor" or "/elevated": foxglove.Grid
TOPIC_AGENTS: Final = "/scene/agents"  # SceneUpdate: a marker and a label per vehicle
TOPIC_PATHS: Final = "/scene/paths"  # SceneUpdate: the path each vehicle drove, per iteration
TOPIC_PLANS: Final = "/scene/plans"  # SceneUpdate: the path the coordinator planned
TOPIC_ASSIGNMENTS: Final = "/scene/assignments"  # SceneUpdate: agent-to-goal lines, goals
TOPIC_FRONTIERS: Final = "/scene/frontiers"  # SceneUpdate: frontier cells of the merged map
TOPIC_ROUTES: Final = "/scene/routes"  # SceneUpdate: watchman tours and their viewpoints
TOPIC_TARGETS: Final = "/scene/targets"  # SceneUpdate: inspection or tracking targets
TOPIC_VIEWPOINTS: Final = "/scene/viewpoints"  # SceneUpdate: candidate watchman viewpoints
TOPIC_FOV: Final = "/scene/fov"  # SceneUpdate: each tracking MAV and its camera footprint
TOPIC_RUN: Final = "/run"  # JSON: the coordinator's iteration and run state
TOPIC_PRESENCE: Final = "/presence"  # JSON: liveliness joins and drops
DERIVED_TOPICS: Final = (
    f"{TOPIC_MAP}/floor",
    f"{TOPIC_MAP}/elevated",
    TOPIC_AGENTS,
    TOPIC_PATHS,
    TOPIC_PLANS,
    TOPIC_ASSIGNMENTS,
    TOPIC_FRONTIERS,
    TOPIC_ROUTES,
    TOPIC_RUN,
    TOPIC_PRESENCE,
)


def pose_topic(agent_id: str) -> str:
    """Topic of one vehicle's foxglove.PoseInFrame."""
    return f"/agents/{agent_id}/pose"


def is_bus_topic(topic: str) -> bool:
    """Whether ``topic`` is a raw bus key (not a derived channel)."""
    return topic.startswith(f"{ROOT}/")


def replay_key(topic: str) -> str:
    """The key a recorded raw message is published on (a resync snapshot: its map key)."""
    if topic.endswith(f"/map{RESYNC_SUFFIX}"):
        return topic[: -len(RESYNC_SUFFIX)]
    return topic


def qos_of_key(key: str) -> QosClass:
    """The stream's QoS class, as the original publisher declared it (protocol/bus.py QOS)."""
    last = key.rsplit("/", 1)[-1]
    if last == "pose":
        return "pose"
    if last == "map":
        return "map"
    return "control"
