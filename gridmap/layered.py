"""Several layers' replicas behind one fusion interface: each sender maps one layer.

A UGV maps the floor with its laser; a MAV maps the elevated layer with its down-facing
depth sensor and sonar (Dewan et al. 2013 §III-A/B). Each agent sends one numbered stream of
deltas (its :class:`~gridmap.replica.MapWriter` for its layer), so the coordinator's fusion
routes a delta to the replica of its layer and answers "fused through" per sender from the
layer that sender maps. A sender that switches layers within one process is refused: its
numbering would be ambiguous.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from gridmap.errors import MapMismatchError
from gridmap.replica import MAX_HELD_CELLS, MAX_HELD_DELTAS, MapReplica, Offer
from protocol.grid import GridGeometry
from protocol.messages import Layer, MapDelta

__all__ = ["LayeredReplica"]


class LayeredReplica:
    """One :class:`MapReplica` per layer; :attr:`cells` is the floor's.

    Args:
        geometry: the grid of every layer.
        layers: the layers kept (the first is the one :attr:`cells` shows).
    """

    def __init__(
        self,
        geometry: GridGeometry,
        layers: Sequence[Layer] = ("floor", "elevated"),
        *,
        max_held_deltas: int = MAX_HELD_DELTAS,
        max_held_cells: int = MAX_HELD_CELLS,
    ) -> None:
        if not layers:
            raise MapMismatchError("a layered replica needs at least one layer")
        self.geometry = geometry
        self.max_held_deltas = max_held_deltas
        self.max_held_cells = max_held_cells
        self.layers: dict[Layer, MapReplica] = {
            layer: MapReplica(
                geometry,
                layer=layer,
                max_held_deltas=max_held_deltas,
                max_held_cells=max_held_cells,
            )
            for layer in layers
        }
        self._first = layers[0]
        #: The layer each sender maps, and the epoch that bound it.
        self._layer_of: dict[str, tuple[Layer, int]] = {}

    @property
    def cells(self) -> npt.NDArray[np.int8]:
        """The first layer's grid (the floor), read-only."""
        return self.layers[self._first].cells

    def layer(self, name: Layer) -> MapReplica:
        """The replica of one layer."""
        return self.layers[name]

    def check(self, delta: MapDelta) -> None:
        """Raise MapMismatchError unless the delta's layer is kept, its grid is this one and
        its sender has not sent another layer in the same epoch."""
        replica = self.layers.get(delta.layer)
        if replica is None:
            raise MapMismatchError(
                f"delta is for layer {delta.layer!r}; this map keeps {sorted(self.layers)}"
            )
        replica.check(delta)
        bound = self._layer_of.get(delta.agent_id)
        if bound is not None and bound[1] == delta.epoch and bound[0] != delta.layer:
            raise MapMismatchError(
                f"{delta.agent_id} maps the {bound[0]} layer in this epoch; a delta for "
                f"{delta.layer!r} is refused (one layer per agent process)"
            )

    def offer(self, delta: MapDelta) -> Offer:
        """Route the delta to its layer's replica (see :meth:`MapReplica.offer`)."""
        self.check(delta)
        bound = self._layer_of.get(delta.agent_id)
        if bound is None or delta.epoch >= bound[1]:
            self._layer_of[delta.agent_id] = (delta.layer, delta.epoch)
        return self.layers[delta.layer].offer(delta)

    def layer_of(self, sender: str) -> Layer | None:
        """The layer ``sender`` maps (None before its first delta)."""
        bound = self._layer_of.get(sender)
        return None if bound is None else bound[0]

    def fused_through(self, sender: str, epoch: int | None = None) -> int:
        """Highest seq of ``sender`` joined with all before it, in the layer it maps."""
        bound = self._layer_of.get(sender)
        layer = self._first if bound is None else bound[0]
        return self.layers[layer].fused_through(sender, epoch)

    def held(self, sender: str | None = None) -> tuple[int, int]:
        """(deltas, cells) held ahead of gaps over every layer."""
        parts = [replica.held(sender) for replica in self.layers.values()]
        return sum(p[0] for p in parts), sum(p[1] for p in parts)
