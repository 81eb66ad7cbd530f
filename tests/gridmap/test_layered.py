"""The coordinator's fusion of several layers: each sender maps one layer."""

from __future__ import annotations

import numpy as np
import pytest

from gridmap.errors import MapMismatchError
from gridmap.layered import LayeredReplica
from protocol.errors import FieldError
from protocol.grid import GridGeometry
from protocol.messages import DETECTED, MapDelta

GEO = GridGeometry(width=4, height=3, resolution_m=0.5)


def _delta(agent: str, layer: str, seq: int, cells: dict[int, int], epoch: int = 1) -> MapDelta:
    idx = np.array(sorted(cells), dtype=np.uint32)
    return MapDelta(
        agent_id=agent,
        epoch=epoch,
        seq=seq,
        layer=layer,  # type: ignore[arg-type]
        geometry=GEO,
        indices=idx,
        values=np.array([cells[int(i)] for i in idx], dtype=np.int8),
    )


def test_deltas_go_to_their_layer_and_count_per_sender() -> None:
    """A UGV's floor deltas and a MAV's elevated deltas land in their own grids; each
    sender's "fused through" is counted in the layer it maps."""
    fusion = LayeredReplica(GEO)
    assert fusion.offer(_delta("ugv1", "floor", 0, {0: 0, 1: 100})) == "applied"
    assert fusion.offer(_delta("mav1", "elevated", 0, {5: DETECTED})) == "applied"
    assert fusion.offer(_delta("mav1", "elevated", 1, {5: 100, 6: 0})) == "applied"
    assert fusion.cells.ravel()[:2].tolist() == [0, 100]
    assert fusion.layer("elevated").cells.ravel()[5:7].tolist() == [100, 0]
    assert fusion.fused_through("ugv1", 1) == 0 and fusion.fused_through("mav1", 1) == 1
    assert fusion.layer_of("mav1") == "elevated" and fusion.layer_of("nobody") is None
    assert (fusion.cells.ravel()[5:7] == -1).all()  # the floor did not get the MAV's cells


def test_a_sender_switching_layers_in_one_epoch_is_refused() -> None:
    """Two numbered streams under one id would be ambiguous: the second layer is refused,
    and nothing already fused is lost; a new process (epoch) may map another layer."""
    fusion = LayeredReplica(GEO)
    fusion.offer(_delta("a", "floor", 0, {0: 0}))
    with pytest.raises(MapMismatchError, match="one layer per agent process"):
        fusion.offer(_delta("a", "elevated", 1, {1: 100}))
    assert fusion.cells.ravel()[0] == 0 and fusion.fused_through("a", 1) == 0
    assert fusion.offer(_delta("a", "elevated", 0, {1: 100}, epoch=2)) == "applied"
    assert fusion.layer_of("a") == "elevated"


def test_detected_is_an_elevated_value_only() -> None:
    """50 (sonar: detected, not mapped) is valid on the elevated layer, refused on the floor."""
    _delta("m", "elevated", 0, {0: DETECTED})
    with pytest.raises(FieldError, match="floor cell values must be -1, 0 or 100, got 50"):
        _delta("u", "floor", 0, {0: DETECTED})
    with pytest.raises(FieldError, match="elevated cell values must be -1, 0, 50 or 100"):
        _delta("m", "elevated", 0, {0: 7})


def test_an_unknown_layer_is_refused() -> None:
    """A replica that keeps the floor only refuses an elevated delta by name."""
    fusion = LayeredReplica(GEO, ("floor",))
    with pytest.raises(MapMismatchError, match="keeps \\['floor'\\]"):
        fusion.offer(_delta("m", "elevated", 0, {0: 100}))
