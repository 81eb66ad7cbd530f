"""The MAV agent: an explorer that flies at a set altitude and maps the elevated layer.

Dewan et al. 2013 §III-B: MAVs follow UGVs until their sonar detects regions no UGV can map
(table tops, desks); an MAV sent to one such region turns *active* and maps the surfaces
below it with its down-facing depth sensor; §III-C.2: it goes back to being a *passive*
follower when the integer program says so (``ha``), and becomes active again only by the
program's decision (``hp``). The agent takes those decisions as the ``role`` of its
:class:`~protocol.messages.Assignment`: ``"active"`` (fly ``path_xy`` to an elevated goal and
map), ``"follow"`` (passive, riding with its UGV: ``path_xy`` is that UGV's path of this
iteration), ``"recall"`` (fly ``path_xy`` back to the UGV, then passive); no goal is hold.
It senses every ``sense_step_m`` whatever its role: a passive MAV's sonar detects regions
while it follows.

The wire (the contract with the coordinator):

- The MAV maps only the elevated layer: its deltas on ``agent/<id>/map`` are
  ``MapDelta(layer="elevated")`` and its resync answers its elevated snapshot. Cell values
  (:func:`elevated_cells`): -1 unknown, 0 NO_SURFACE (seen from above: no surface),
  :data:`~protocol.messages.DETECTED` 50 (the sonar found a surface no depth reading has
  mapped), 100 SURFACE (mapped from above); the join is the cell-wise ``max``.
- It keeps replicas of the coordinator's floor broadcast (``coord/map``, as a UGV does) and
  of its elevated one (``coord/elevated``, snapshot ``coord/elevated/snapshot``); a gap in
  either fetches that snapshot at once.
- Its paths are checked and planned on the *air map* (:func:`air_cells`): walls block it,
  desks do not (it flies above them), unknown does not block.
"""

from __future__ import annotations

import logging
import math
import time
from typing import ClassVar, Final, Literal

import numpy as np
import numpy.typing as npt

from agents.backend import ElevatedSensor, PathPlanner, VehicleBackend
from agents.base import AgentConfig
from agents.errors import AgentConfigError
from agents.explorer import ExplorerAgent
from gridmap.elevated import ElevatedObservation
from gridmap.errors import MapMismatchError
from gridmap.replica import MapReplica
from protocol import codec, keys
from protocol.errors import ProtocolError
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from protocol.loop import Clock
from protocol.messages import DETECTED, Assignment, Layer, MapDelta, Outcome
from protocol.port import BusPort

__all__ = ["MAV_ROLES", "MavAgent", "MavMode", "air_cells", "elevated_cells"]

log = logging.getLogger(__name__)

#: The roles of a MAV's order with a goal (module docstring).
MAV_ROLES: Final = ("active", "follow", "recall")
#: The paper's two states of a MAV (§III-B).
MavMode = Literal["passive", "active"]


def elevated_cells(
    observation: ElevatedObservation,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int8]]:
    """One MAV reading as elevated-layer cells: (sorted flat indices, values).

    The depth footprint gives SURFACE 100 or NO_SURFACE 0; a cell the sonar detected is
    DETECTED 50 unless the footprint mapped it SURFACE: readings of one cell combine by
    ``max``, the layer's join (UNKNOWN < NO_SURFACE < DETECTED < SURFACE).
    """
    idx = np.union1d(observation.indices, observation.detected).astype(np.int64)
    values = np.full(idx.size, UNKNOWN, dtype=np.int8)
    values[np.searchsorted(idx, observation.detected)] = DETECTED
    at = np.searchsorted(idx, observation.indices)
    values[at] = np.maximum(values[at], observation.states)
    return idx, values


def air_cells(floor: npt.NDArray[np.int8], elevated: npt.NDArray[np.int8]) -> npt.NDArray[np.int8]:
    """The map a MAV flies in: a cell is a wall iff OCCUPIED on the floor and not known
    elevated (< DETECTED); a desk (elevated >= DETECTED) is free air, unknown stays unknown.

    The floor map has desks OCCUPIED (a UGV's laser hits them); the elevated layer tells them
    from walls (§III-A: walls block everyone, desks only UGVs).
    """
    if floor.shape != elevated.shape:
        raise MapMismatchError(f"floor {floor.shape} and elevated {elevated.shape} grids differ")
    air = np.array(floor, dtype=np.int8)
    air[(floor == OCCUPIED) & (elevated >= DETECTED)] = FREE
    return air


class _AtAltitude:
    """The MAV's sensors as the explorer's range sensor: readings at a fixed altitude, as
    elevated-layer cells."""

    def __init__(self, sensor: ElevatedSensor, altitude_m: float) -> None:
        self.sensor = sensor
        self.altitude_m = altitude_m
        self.geometry: GridGeometry = sensor.geometry

    def observe(
        self, x_m: float, y_m: float, yaw_rad: float
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int8]]:
        return elevated_cells(self.sensor.observe(x_m, y_m, self.altitude_m, yaw_rad))


class MavAgent(ExplorerAgent):
    """A micro-air vehicle: flies ``path_xy`` at ``altitude_m`` and maps the elevated layer.

    Raises:
        AgentConfigError: ``config.kind`` is not ``"mav"``, or the altitude is not a finite
            number > 0.
    """

    layer: ClassVar[Layer] = "elevated"

    def __init__(
        self,
        bus: BusPort,
        config: AgentConfig,
        *,
        vehicle: VehicleBackend,
        sensor: ElevatedSensor,
        planner: PathPlanner,
        altitude_m: float,
        clock: Clock = time.monotonic,
    ) -> None:
        if config.kind != "mav":
            raise AgentConfigError(f"a MavAgent needs kind 'mav', got {config.kind!r}")
        if not (math.isfinite(altitude_m) and altitude_m > 0):
            raise AgentConfigError(f"altitude_m must be a finite number > 0, got {altitude_m}")
        super().__init__(
            bus,
            config,
            vehicle=vehicle,
            sensor=_AtAltitude(sensor, altitude_m),
            planner=planner,
            clock=clock,
        )
        self.altitude_m = altitude_m
        #: The coordinator's elevated broadcasts (every MAV's depth and sonar, fused).
        self.coord_elevated = MapReplica(self.geometry, layer="elevated", gaps="resync")
        #: Passive (following its UGV) until an order makes it active (§III-B).
        self.mode: MavMode = "passive"
        self._k_coord_elevated = keys.coord_key(config.fleet, "elevated")
        self._k_elevated_snapshot = keys.coord_key(config.fleet, "elevated/snapshot")

    # -- wiring ---------------------------------------------------------------------------

    def _wire(self) -> None:
        super()._wire()
        self.loop.subscribe(self._k_coord_elevated, self._take_coord_elevated)

    def _start(self) -> None:
        self._fetch_elevated_snapshot()
        super()._start()

    def _take_coord_elevated(self, key: str, payload: bytes) -> None:
        self._join_coord_elevated(codec.decode(payload, MapDelta))

    def _join_coord_elevated(self, delta: MapDelta) -> None:
        self._check_coord_sender(delta)
        if self.coord_elevated.offer(delta) == "gap":
            self._fetch_elevated_snapshot()  # a new coordinator, or a broadcast was lost

    def _fetch_elevated_snapshot(self) -> None:
        self._fetch_snapshot(self._k_elevated_snapshot, self._join_coord_elevated)

    # -- the hooks of an iteration --------------------------------------------------------

    @property
    def elevated_cells(self) -> npt.NDArray[np.int8]:
        """The elevated layer this MAV knows: the coordinator's broadcasts joined with own."""
        return np.maximum(self.coord_elevated.cells, self.own_cells)

    def _plan_window(self, rows: slice, cols: slice) -> npt.NDArray[np.int8]:
        elevated = np.maximum(self.coord_elevated.cells[rows, cols], self.own_cells[rows, cols])
        return air_cells(self.coord_map.cells[rows, cols], elevated)

    def _check_assignment(self, assignment: Assignment) -> None:
        if assignment.has_goal and assignment.role not in MAV_ROLES:
            raise ProtocolError(
                f"a MAV's order with a goal has role {' / '.join(MAV_ROLES)}, "
                f"got {assignment.role!r}"
            )

    def _after_wait(self, assignment: Assignment) -> list[tuple[float, float]] | None:
        """With the plan's floor map in, fetch the elevated layer the plan was made on (the
        coordinator answers it as last broadcast; the order does not name its seq) and check
        the coordinator's path again: blocked only by what the elevated broadcast had not
        yet told, it is driven; blocked still, the MAV plans its own."""
        self._fetch_elevated_snapshot()
        return self._planned_path(assignment)

    def _executed(self, assignment: Assignment, outcome: Outcome) -> None:
        if not assignment.has_goal:
            return
        before = self.mode
        if assignment.role == "active":
            self.mode = "active"
        elif assignment.role == "follow" or (assignment.role == "recall" and outcome == "reached"):
            self.mode = "passive"
        if self.mode != before:
            log.info(
                "%s: %s -> %s (iteration %d, %s)",
                self.config.agent_id,
                before,
                self.mode,
                assignment.iteration,
                assignment.role,
            )

    def _altitude_m(self) -> float:
        return self.altitude_m
