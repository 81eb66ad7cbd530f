"""Occupancy grids: ROS map_server maps, the delta-synchronised map, traversability, planning."""

from gridmap.errors import GridMapError, MapError, MapMismatchError, PlanningError
from gridmap.occupancy import OccupancyMap, reachable_free

__all__ = [
    "GridMapError",
    "MapError",
    "MapMismatchError",
    "OccupancyMap",
    "PlanningError",
    "reachable_free",
]
