"""The elevated map: the cell-wise join's laws, observations, validation and coverage."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gridmap.elevated import (
    NO_SURFACE,
    SURFACE,
    UNKNOWN,
    ElevatedCoverage,
    ElevatedMap,
    ElevatedObservation,
    layered_coverage,
)
from gridmap.errors import MapError, MapMismatchError
from protocol.grid import GridGeometry
from protocol.messages import MapDelta

GEO = GridGeometry(width=4, height=3, resolution_m=0.5)


@st.composite
def maps(draw: st.DrawFn) -> ElevatedMap:
    """Random valid elevated maps on GEO (heights from a small set, so joins meet equal ones)."""
    n = GEO.size
    states = np.array(draw(st.lists(st.sampled_from([-1, 0, 100]), min_size=n, max_size=n)))
    heights = np.array(draw(st.lists(st.sampled_from([0.5, 0.75, 1.0]), min_size=n, max_size=n)))
    detected = np.array(draw(st.lists(st.booleans(), min_size=n, max_size=n)))
    return ElevatedMap.from_arrays(
        GEO,
        states=states.astype(np.int8).reshape(3, 4),
        heights_m=np.where(states == SURFACE, heights, 0.0).astype(np.float32).reshape(3, 4),
        detected=detected.reshape(3, 4),
    )


@settings(max_examples=30, deadline=None)
@given(maps(), maps())
def test_join_is_commutative(a: ElevatedMap, b: ElevatedMap) -> None:
    """a ⊔ b == b ⊔ a."""
    assert a.joined(b) == b.joined(a)


@settings(max_examples=30, deadline=None)
@given(maps())
def test_join_is_idempotent(a: ElevatedMap) -> None:
    """a ⊔ a == a."""
    assert a.joined(a) == a


@settings(max_examples=25, deadline=None)
@given(maps(), maps(), maps())
def test_join_is_associative(a: ElevatedMap, b: ElevatedMap, c: ElevatedMap) -> None:
    """(a ⊔ b) ⊔ c == a ⊔ (b ⊔ c)."""
    assert a.joined(b).joined(c) == a.joined(b.joined(c))


@settings(max_examples=25, deadline=None)
@given(maps(), maps())
def test_join_is_an_upper_bound(a: ElevatedMap, b: ElevatedMap) -> None:
    """The join is at or above each side in every component."""
    j = a.joined(b)
    for side in (a, b):
        assert np.all(j.states >= side.states)
        assert np.all(j.heights_m >= side.heights_m)
        assert np.all(j.detected >= side.detected)


def _obs(cells: dict[int, tuple[int, float]], detected: list[int]) -> ElevatedObservation:
    idx = sorted(cells)
    return ElevatedObservation(
        geometry=GEO,
        indices=np.array(idx, dtype=np.int64),
        states=np.array([cells[i][0] for i in idx], dtype=np.int8),
        heights_m=np.array([cells[i][1] for i in idx], dtype=np.float32),
        detected=np.array(sorted(detected), dtype=np.int64),
    )


def test_apply_joins_an_observation_and_counts_changes() -> None:
    """Applying sets the cells and flags and counts them; applying again changes nothing."""
    emap = ElevatedMap(GEO)
    obs = _obs({1: (SURFACE, 0.75), 2: (NO_SURFACE, 0.0)}, [1, 5])
    assert emap.apply(obs) == 4
    assert emap.apply(obs) == 0
    flat = emap.states.reshape(-1)
    assert flat[1] == SURFACE and flat[2] == NO_SURFACE and flat[0] == UNKNOWN
    assert emap.heights_m.reshape(-1)[1] == pytest.approx(0.75)
    assert emap.mapped_count == 1
    # Cell 5 is detected and not mapped; cell 1 is detected and mapped.
    assert np.flatnonzero(emap.detected_unmapped).tolist() == [5]


def test_observations_in_any_order_give_one_map() -> None:
    """Two observations applied in either order give equal maps."""
    a = _obs({1: (SURFACE, 0.75), 3: (NO_SURFACE, 0.0)}, [7])
    b = _obs({3: (NO_SURFACE, 0.0), 7: (SURFACE, 1.0)}, [1])
    first, second = ElevatedMap(GEO), ElevatedMap(GEO)
    first.apply(a)
    first.apply(b)
    second.apply(b)
    second.apply(a)
    assert first == second


def test_states_travel_in_an_elevated_map_delta() -> None:
    """The state array is a valid MapDelta payload of layer 'elevated'."""
    emap = ElevatedMap(GEO)
    emap.apply(_obs({1: (SURFACE, 0.75), 2: (NO_SURFACE, 0.0)}, []))
    flat = emap.states.reshape(-1)
    idx = np.flatnonzero(flat != UNKNOWN).astype(np.uint32)
    delta = MapDelta(
        agent_id="mav1", epoch=0, seq=0, layer="elevated", geometry=GEO,
        indices=idx, values=flat[idx].copy(),
    )  # fmt: skip
    assert delta.values.tolist() == [SURFACE, NO_SURFACE]


@pytest.mark.parametrize(
    ("cells", "match"),
    [
        ({1: (SURFACE, 0.0)}, "height > 0"),
        ({1: (NO_SURFACE, 0.5)}, "must be 0 where"),
        ({1: (SURFACE, float("nan"))}, "finite"),
        ({1: (UNKNOWN, 0.0)}, "states must be 0 or 100"),
        ({1: (50, 0.0)}, "states must be 0 or 100"),
    ],
)
def test_bad_observation_values_are_rejected(
    cells: dict[int, tuple[int, float]], match: str
) -> None:
    """Observations with impossible state/height pairs raise MapError."""
    with pytest.raises(MapError, match=match):
        _obs(cells, [])


def test_bad_observation_indices_are_rejected() -> None:
    """Unsorted or off-grid indices raise MapError."""
    empty = ElevatedObservation.empty(GEO)
    with pytest.raises(MapError, match="strictly increasing"):
        ElevatedObservation(
            geometry=GEO,
            indices=empty.indices,
            states=empty.states,
            heights_m=empty.heights_m,
            detected=np.array([3, 1], dtype=np.int64),
        )
    with pytest.raises(MapError, match="off the grid"):
        _obs({GEO.size: (NO_SURFACE, 0.0)}, [])


def test_other_grids_are_refused() -> None:
    """Joining a map or an observation of another grid raises MapMismatchError."""
    other = GridGeometry(width=4, height=3, resolution_m=0.25)
    with pytest.raises(MapMismatchError):
        ElevatedMap(GEO).join(ElevatedMap(other))
    with pytest.raises(MapMismatchError):
        ElevatedMap(GEO).apply(ElevatedObservation.empty(other))


def test_from_arrays_checks_shapes_and_dtypes() -> None:
    """Wrong shapes or dtypes raise MapError naming the array."""
    states = np.full((3, 4), -1, dtype=np.int8)
    heights = np.zeros((3, 4), dtype=np.float32)
    detected = np.zeros((3, 4), dtype=bool)
    with pytest.raises(MapError, match="detected shape"):
        ElevatedMap.from_arrays(
            GEO, states=states, heights_m=heights, detected=np.zeros((4, 3), dtype=bool)
        )
    wrong: Any = np.zeros((3, 4))  # float64: the check under test
    with pytest.raises(MapError, match="float32"):
        ElevatedMap.from_arrays(GEO, states=states, heights_m=wrong, detected=detected)
    made = ElevatedMap.from_arrays(GEO, states=states, heights_m=heights, detected=detected)
    assert made == ElevatedMap(GEO)


def test_views_are_read_only() -> None:
    """The exposed arrays cannot be written through."""
    emap = ElevatedMap(GEO)
    with pytest.raises(ValueError, match="read-only"):
        emap.states[0, 0] = SURFACE


def test_layered_coverage_counts_both_layers() -> None:
    """Hand-computed: floor 30/40, elevated 5/10, total 35/50."""
    cov = layered_coverage(floor_known=30, floor_total=40, elevated_known=5, elevated_total=10)
    assert (cov.floor, cov.elevated, cov.total) == (0.75, 0.5, 0.7)
    assert cov.to_dict() == {"floor": 0.75, "elevated": 0.5, "total": 0.7}


def test_nothing_to_map_counts_as_covered() -> None:
    """With no elevated area, elevated coverage is 1 and total is the floor's."""
    cov = layered_coverage(floor_known=3, floor_total=4, elevated_known=0, elevated_total=0)
    assert cov.elevated == 1.0 and cov.total == 0.75


def test_layered_coverage_rejects_impossible_counts() -> None:
    """known > total raises MapError."""
    with pytest.raises(MapError, match="elevated"):
        layered_coverage(floor_known=0, floor_total=1, elevated_known=2, elevated_total=1)


def test_elevated_coverage_counts_truth_cells_mapped() -> None:
    """Only SURFACE cells of the truth mask count."""
    truth = np.zeros((3, 4), dtype=bool)
    truth[0, :2] = True
    states = np.full((3, 4), UNKNOWN, dtype=np.int8)
    states[0, 0] = SURFACE
    states[2, 3] = SURFACE  # not in the truth: not counted
    meter = ElevatedCoverage(truth)
    assert meter.known(states) == 1 and meter.of(states) == 0.5
