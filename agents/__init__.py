"""Vehicle agents: one vehicle, one process, one Zenoh session."""

from agents.backend import (
    ElevatedSensor,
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
from agents.mav import MAV_ROLES, MavAgent, air_cells, elevated_cells
from agents.tracking_peer import LocalDecider, PeerConfig, TrackingPeer
from agents.tracking_worker import PeerWorker

__all__ = [
    "MAV_ROLES",
    "AgentConfig",
    "AgentConfigError",
    "AgentError",
    "AgentStats",
    "ElevatedSensor",
    "ExplorerAgent",
    "InspectionAgent",
    "LocalDecider",
    "MavAgent",
    "PathPlanner",
    "PeerConfig",
    "PeerWorker",
    "RangeSensor",
    "TargetCamera",
    "TrackingPeer",
    "VehicleAgent",
    "VehicleBackend",
    "VehiclePose",
    "air_cells",
    "elevated_cells",
]
