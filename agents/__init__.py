"""Vehicle agents: one vehicle, one process, one Zenoh session."""

from agents.backend import (
    PathPlanner,
    RangeSensor,
    TargetCamera,
    VehicleBackend,
    VehiclePose,
)
from agents.base import AgentConfig, AgentStats, VehicleAgent
from agents.errors import AgentConfigError, AgentError
from agents.explorer import ExplorerAgent
from agents.inspector import InspectionAgent
from agents.tracking_peer import LocalDecider, PeerConfig, TrackingPeer
from agents.tracking_worker import PeerWorker

__all__ = [
    "AgentConfig",
    "AgentConfigError",
    "AgentError",
    "AgentStats",
    "ExplorerAgent",
    "InspectionAgent",
    "LocalDecider",
    "PathPlanner",
    "PeerConfig",
    "PeerWorker",
    "RangeSensor",
    "TargetCamera",
    "TrackingPeer",
    "VehicleAgent",
    "VehicleBackend",
    "VehiclePose",
]
