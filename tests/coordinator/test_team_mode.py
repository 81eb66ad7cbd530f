"""Team mode's parts: per-sender maps, team leaders (Dewan et al. 2013 §IV)."""

from __future__ import annotations

import numpy as np

from coordinator.services.sender_maps import SenderLayers
from coordinator.team_mode import team_leader
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from protocol.messages import MapDelta

GEO = GridGeometry(width=4, height=2, resolution_m=1.0)


def _delta(agent: str, seq: int, cells: dict[int, int]) -> MapDelta:
    return MapDelta(
        agent_id=agent,
        epoch=1,
        seq=seq,
        layer="floor",
        geometry=GEO,
        indices=np.array(sorted(cells), dtype=np.uint32),
        values=np.array([cells[i] for i in sorted(cells)], dtype=np.int8),
    )


def test_joined_holds_only_the_members_cells() -> None:
    """A team's map is the join of its members' deltas; the fusion holds everyone's."""
    maps = SenderLayers(GEO)
    maps.offer(_delta("ugv1", 0, {0: FREE, 1: OCCUPIED}))
    maps.offer(_delta("ugv2", 0, {1: FREE, 5: FREE}))
    floor, elevated = maps.joined(["ugv1"])
    assert floor.reshape(-1).tolist() == [FREE, OCCUPIED] + [UNKNOWN] * 6
    assert bool((elevated == UNKNOWN).all())
    both, _ = maps.joined(["ugv1", "ugv2"])
    np.testing.assert_array_equal(both, maps.cells)


def test_a_sender_replica_waits_for_a_gap_like_the_fusion() -> None:
    """A delta past a gap reaches a member's map only once the gap is filled."""
    maps = SenderLayers(GEO)
    maps.offer(_delta("ugv1", 1, {2: FREE}))
    assert bool((maps.joined(["ugv1"])[0] == UNKNOWN).all())
    maps.offer(_delta("ugv1", 0, {3: FREE}))
    assert maps.joined(["ugv1"])[0].reshape(-1)[2:4].tolist() == [FREE, FREE]


def test_the_leader_is_the_lowest_ugv_id_in_natural_order() -> None:
    """ugv2 leads before ugv10, and a MAV never leads a team with a UGV."""
    kinds = {"ugv10": "ugv", "ugv2": "ugv", "mav1": "mav"}
    assert team_leader(("ugv10", "ugv2", "mav1"), kinds) == "ugv2"
