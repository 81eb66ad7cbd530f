"""The Noon–Bean ATSP: its brute-force optimum is the GTSP optimum (penalties are right)."""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np
import pytest

from coordinator.errors import WatchmanError
from coordinator.watchman import (
    DepotCosts,
    GtspInstance,
    Pairing,
    brute_force_gtsp,
    build_atsp,
    decode_tour,
    held_karp_atsp,
    route_cost,
)

Builder = Callable[..., GtspInstance]


def test_held_karp_equals_permutations() -> None:
    """Held–Karp finds the cheapest Hamiltonian cycle found by trying every order."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        c = rng.integers(1, 50, (6, 6)).astype(np.int64)
        best = min(
            sum(int(c[a, b]) for a, b in itertools.pairwise((0, *p, 0)))
            for p in itertools.permutations(range(1, 6))
        )
        cost, tour = held_karp_atsp(c)
        assert cost == best
        assert sum(int(c[a, b]) for a, b in itertools.pairwise([*tour, tour[0]])) == best


def _atsp_optimum(inst: GtspInstance) -> tuple[float, float]:
    red = build_atsp(inst)
    cost, tour = held_karp_atsp(red.cost)
    routes, finishes = decode_tour(red, tour)
    walk = (cost - red.clusters * red.beta) / red.scale
    return walk, route_cost(inst, routes, finishes)


@pytest.mark.parametrize("layout", ["free", "same", "same-finish"])
@pytest.mark.parametrize("m", [1, 2, 3])
def test_atsp_optimum_equals_gtsp_optimum(make_instance: Builder, layout: str, m: int) -> None:
    """For SAMEDEPOT, SAMEFINISHDEPOT, INTERCHANGEABLEDEPOTS the ATSP optimum minus k·β is the
    GTSP optimum, and its decoded routes have exactly that length."""
    checked = 0
    for seed in range(12):
        inst = make_instance(seed, n=4, k=3, m=m, layout=layout, integer=True)
        if sum(len(c) for c in inst.clusters) + 2 * m > 12:
            continue  # keep Held–Karp fast
        best = brute_force_gtsp(inst).cost
        walk, decoded = _atsp_optimum(inst)
        assert walk == best
        assert decoded == best
        checked += 1
    assert checked >= 3


def test_atsp_closed_tour_equals_gtsp_optimum(make_instance: Builder) -> None:
    """Without depots (plain Noon–Bean) the ATSP optimum is the GTSP optimum."""
    for seed in range(6):
        inst = make_instance(seed, n=5, k=4, layout="closed", integer=True)
        assert _atsp_optimum(inst)[1] == brute_force_gtsp(inst).cost


def _far_viewpoint_instance() -> GtspInstance:
    """Depot at 0; viewpoints 1 and 2 near it see one target each; 3 is far, sees both."""
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [10.0, 10.0]])
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    v = [1, 2, 3]
    return GtspInstance(
        distance=d[np.ix_(v, v)].copy(),
        clusters=((0, 2), (1, 2)),
        depots=DepotCosts(
            start=d[np.ix_([0], v)].copy(),
            finish=d[np.ix_(v, [0])].copy(),
            direct=np.zeros((1, 1)),
        ),
    )


def test_thesis_alpha_prefers_fewer_viewpoints_over_shorter_tours() -> None:
    """With the thesis's α the ATSP optimum is a longer tour (one far viewpoint)."""
    inst = _far_viewpoint_instance()
    best = brute_force_gtsp(inst)
    assert best.cost == pytest.approx(2 + np.sqrt(2))
    red = build_atsp(inst, scale=1000.0, thesis_alpha=True)
    routes, finishes = decode_tour(red, held_karp_atsp(red.cost)[1])
    assert routes == ((2,),)
    assert route_cost(inst, routes, finishes) > 5 * best.cost


def test_without_alpha_the_short_tour_wins() -> None:
    """Without α the same instance decodes to the shortest tour."""
    inst = _far_viewpoint_instance()
    red = build_atsp(inst, scale=1000.0)
    routes, finishes = decode_tour(red, held_karp_atsp(red.cost)[1])
    assert route_cost(inst, routes, finishes) == pytest.approx(brute_force_gtsp(inst).cost)


def test_scaled_real_costs_stay_within_reported_rounding_bound(make_instance: Builder) -> None:
    """With real distances and integer scaling, the decoded optimum is within the bound."""
    for seed in range(4):
        inst = make_instance(seed, n=4, k=3, m=1, layout="free")
        red = build_atsp(inst, scale=10.0)
        routes, finishes = decode_tour(red, held_karp_atsp(red.cost)[1])
        err = route_cost(inst, routes, finishes) - brute_force_gtsp(inst).cost
        assert -1e-9 <= err <= red.rounding_error_bound


def test_fixed_pairing_is_rejected(make_instance: Builder) -> None:
    """Robots bound to their own depots are not expressible; the error says so."""
    inst = make_instance(0, m=2, layout="own")
    assert inst.pairing is Pairing.FIXED
    with pytest.raises(WatchmanError, match="MILP"):
        build_atsp(inst)


def test_decode_rejects_missing_edge(make_instance: Builder) -> None:
    """A tour that uses a non-existent edge is rejected rather than decoded."""
    red = build_atsp(make_instance(1, n=4, k=2, m=1, layout="free"))
    n_nodes = red.cost.shape[0]
    nc = len(red.copies)
    tour = [nc, nc + 1, *range(nc)]  # start -> finish -> copies: finish -> copy is missing
    assert len(tour) == n_nodes
    with pytest.raises(WatchmanError, match="missing edge"):
        decode_tour(red, tour)


def test_single_cluster_closed_tour_decodes() -> None:
    """A closed ATSP whose copies all lie in one cluster decodes to one vertex."""
    inst = GtspInstance(distance=np.array([[0.0, 3.0], [3.0, 0.0]]), clusters=((0, 1),))
    red = build_atsp(inst)
    _, tour = held_karp_atsp(red.cost)
    routes, _ = decode_tour(red, tour)
    assert len(routes) == 1 and len(routes[0]) == 1
