"""The fused map that also keeps what each sender mapped: the maps teams plan on (§IV).

In team mode each team's planner sees only the map its members' deltas brought it (Dewan et
al. 2013 §VI: the teams "are unable to share information related to the map structure
amongst them"). :class:`SenderLayers` is the coordinator's fused map (a
:class:`~gridmap.layered.LayeredReplica`) that, next to the fusion, joins every delta into a
replica of its own sender's layer; :meth:`SenderLayers.joined` gives the join of some
senders' layers. A sender's replica follows the same numbering, gap and resync rules as the
fusion (it is offered the same deltas and snapshots), so it holds exactly what the fusion
holds of that sender.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from gridmap.layered import LayeredReplica
from gridmap.replica import MapReplica, Offer
from protocol.grid import UNKNOWN, GridGeometry
from protocol.messages import Layer, MapDelta

__all__ = ["SenderLayers"]


class SenderLayers(LayeredReplica):
    """A :class:`LayeredReplica` that also keeps every sender's own layers."""

    def __init__(
        self, geometry: GridGeometry, layers: Sequence[Layer] = ("floor", "elevated")
    ) -> None:
        super().__init__(geometry, layers)
        self._own: dict[tuple[str, Layer], MapReplica] = {}

    def offer(self, delta: MapDelta) -> Offer:
        """Join into the fusion (see :meth:`LayeredReplica.offer`) and the sender's layer."""
        result = super().offer(delta)
        slot = (delta.agent_id, delta.layer)
        own = self._own.get(slot)
        if own is None:
            own = MapReplica(
                self.geometry,
                layer=delta.layer,
                max_held_deltas=self.max_held_deltas,
                max_held_cells=self.max_held_cells,
            )
            self._own[slot] = own
        own.offer(delta)
        return result

    def own(self, sender: str, layer: Layer = "floor") -> npt.NDArray[np.int8] | None:
        """What ``sender`` mapped of ``layer`` (None: nothing received)."""
        replica = self._own.get((sender, layer))
        return None if replica is None else replica.cells

    def joined(self, members: Sequence[str]) -> tuple[npt.NDArray[np.int8], npt.NDArray[np.int8]]:
        """(floor, elevated): the join of what ``members`` mapped; UNKNOWN elsewhere."""
        shape = (self.geometry.height, self.geometry.width)
        layers: tuple[Layer, Layer] = ("floor", "elevated")
        out = {layer: np.full(shape, UNKNOWN, dtype=np.int8) for layer in layers}
        for member in members:
            for layer in layers:
                grid = out[layer]
                replica = self._own.get((member, layer))
                if replica is not None:
                    np.maximum(grid, replica.cells, out=grid)
        return out["floor"], out["elevated"]
