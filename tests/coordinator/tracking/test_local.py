"""The layered local algorithm: bound, feasibility, locality and message assembly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coordinator.tracking.bottleneck import solve_bottleneck
from coordinator.tracking.errors import TrackingError
from coordinator.tracking.generator import random_instance
from coordinator.tracking.layered import LayeredLP, fractional_bound, local_decision
from coordinator.tracking.local import bottleneck_value, run_local
from coordinator.tracking.model import Primitive, Robot, TrackingProblem
from coordinator.tracking.views import cut_view, merge_records, rounds_needed
from tests.coordinator.tracking.helpers import small


def _inst(seed: int, weighted: bool) -> TrackingProblem:
    rng = np.random.default_rng(seed)
    return random_instance(
        rng,
        robots=int(rng.integers(3, 9)),
        targets=int(rng.integers(4, 13)),
        degree=float(rng.uniform(1.0, 3.0)),
        primitives_per_robot=int(rng.integers(1, 4)),
        weighted=weighted,
    )


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), h=st.integers(1, 2), weighted=st.booleans())
def test_fractional_solution_is_feasible_and_meets_bound(seed: int, h: int, weighted: bool) -> None:
    """x satisfies every robot row and w(x) >= fractional_bound * w* of the LP optimum."""
    p = _inst(seed, weighted)
    run = run_local(p, h, 0.1)
    for r in p.robots:
        load = math.fsum(q.robot_weight * run.x[q.primitive_id] for q in r.primitives)
        assert load <= 1.0 + 1e-9
    assert min(run.x.values()) >= -1e-12
    omega = solve_bottleneck(p).omega
    assert bottleneck_value(p, run.x) >= fractional_bound(p, h, 0.1) * omega - 1e-9


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), h=st.integers(1, 2))
def test_decision_on_cut_view_equals_full_problem(seed: int, h: int) -> None:
    """Every robot's x computed on its 3h-hop view equals the full-problem computation."""
    p = _inst(seed, seed % 2 == 0)
    full = LayeredLP(p, h, 0.1)
    for r in p.robots:
        pids = [q.primitive_id for q in r.primitives]
        d = local_decision(r.robot_id, cut_view(p, r.robot_id, rounds_needed(h)), h, 0.1)
        assert d.x == full.x_of(pids)


def test_local_never_violates_one_primitive_per_robot() -> None:
    """The rounded local choice names one own primitive for every robot."""
    for seed in range(8):
        p = small(seed)
        p.validate_choice(run_local(p, 2, 0.1).chosen)


def test_merge_rejects_conflicting_records() -> None:
    """Two different records for one robot id are refused."""
    a = small(5, weighted=True).robots[0]
    first = a.primitives[0]
    b = Robot(
        robot_id=a.robot_id,
        primitives=(
            Primitive(primitive_id=first.primitive_id, robot_weight=99.0, sensing=first.sensing),
            *a.primitives[1:],
        ),
    )
    with pytest.raises(TrackingError, match="different records"):
        merge_records([a, b])


def test_decision_is_independent_of_record_order() -> None:
    """A view merged from records in reverse order gives the identical decision."""
    p = _inst(9, True)
    r0 = p.robots[0].robot_id
    recs = list(cut_view(p, r0, 6).robots)
    a = local_decision(r0, merge_records(recs), 2, 0.1)
    b = local_decision(r0, merge_records(reversed(recs)), 2, 0.1)
    assert a == b


def test_rounds_are_three_per_layer() -> None:
    """The local run reports 3h rounds."""
    assert run_local(small(1), 2, 0.1).rounds == 6 == rounds_needed(2)


def test_zero_layers_is_rejected() -> None:
    """h = 0 gives no guarantee and is refused."""
    with pytest.raises(TrackingError, match="h must be"):
        LayeredLP(small(1), 0, 0.1)
