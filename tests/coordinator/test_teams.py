"""Team formation (Dewan et al. 2013 §IV): the graph of Eq. 9–10, the trigger, the partition."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coordinator.errors import CoordinatorError
from coordinator.team_graph import (
    TeamError,
    UgvGraph,
    guess_team_count,
    metis_weights,
    pair_distances,
    ugv_visibility,
)
from coordinator.team_partition import MetisPartitioner, cut_weight
from coordinator.teams import TeamAssignment, TeamFormationConfig, form_teams
from protocol.grid import OCCUPIED
from tests.coordinator.test_team_graph import _walled_map

AUTO = TeamFormationConfig(mode="auto", split_distance_m=20.0)


def _graph(xy: npt.ArrayLike) -> UgvGraph:
    points = np.asarray(xy, dtype=np.float64)
    return UgvGraph.from_positions([f"u{i}" for i in range(len(points))], points)


def _two_groups(rng: np.random.Generator, n_a: int, n_b: int, gap_m: float) -> UgvGraph:
    a = rng.normal(0.0, 1.5, (n_a, 2))
    b = rng.normal(0.0, 1.5, (n_b, 2)) + np.array([gap_m, 0.0])
    return _graph(np.vstack([a, b]))


# -- number of teams (§IV) -------------------------------------------------------------------


def test_guess_counts_mutually_far_ugvs_farthest_first() -> None:
    """§IV guess: farthest-first set of UGVs pairwise beyond the threshold."""
    clusters = np.array([[0, 0], [1, 0], [50, 0], [51, 1], [0, 50], [1, 51]], dtype=float)
    assert guess_team_count(pair_distances(clusters), 20.0) == 3
    assert guess_team_count(pair_distances(clusters), 100.0) == 1
    # A chain 15 m apart: ends are 45 m apart, the middle ones within 20 m of an end.
    line = np.array([[0, 0], [15, 0], [30, 0], [45, 0]], dtype=float)
    assert guess_team_count(pair_distances(line), 20.0) == 2
    d = pair_distances(line)
    d[:2, 2:] = d[2:, :2] = math.inf  # no path between the halves: still two
    assert guess_team_count(d, 20.0) == 2
    assert guess_team_count(np.full((1, 1), 0.0), 1.0) == 1


def test_trigger_and_reasons() -> None:
    """Eq. 11: below the D threshold one team; above it the guess; off; forced."""
    graph = _graph([[0, 0], [1, 0], [40, 0], [41, 0]])
    d_total = graph.total_distance_m
    below = form_teams(
        graph, {}, TeamFormationConfig(mode="auto", total_distance_threshold_m=d_total)
    )
    assert (below.k, below.reason) == (1, "below threshold")
    above = form_teams(
        graph, {}, TeamFormationConfig(mode="auto", total_distance_threshold_m=d_total - 1)
    )
    assert (above.k, above.reason) == (2, "auto k")
    off = form_teams(graph, {}, TeamFormationConfig())
    assert (off.k, off.reason) == (1, "off")
    assert off.total_distance_m == pytest.approx(d_total)
    forced = form_teams(graph, {}, TeamFormationConfig(mode="forced", forced_k=3))
    assert (forced.k, forced.reason) == (3, "forced k")
    assert form_teams(graph, {}, TeamFormationConfig(mode="forced", forced_k=4)).k == 4


def test_option_parsing() -> None:
    """--teams off|auto|K."""
    assert TeamFormationConfig.from_option("off").mode == "off"
    assert TeamFormationConfig.from_option("auto", split_distance_m=5.0).split_distance_m == 5.0
    forced = TeamFormationConfig.from_option("3")
    assert (forced.mode, forced.forced_k) == ("forced", 3)
    with pytest.raises(TeamError, match="teams must be 'off', 'auto' or a number >= 1, got 'x'"):
        TeamFormationConfig.from_option("x")
    with pytest.raises(TeamError, match="got '0'"):
        TeamFormationConfig.from_option("0")


# -- partition properties --------------------------------------------------------------------


@st.composite
def _fleets(draw: st.DrawFn) -> tuple[UgvGraph, dict[str, str], TeamFormationConfig]:
    n = draw(st.integers(1, 12))
    coords = st.floats(-60.0, 60.0, allow_nan=False, allow_infinity=False)
    xy = np.array(draw(st.lists(st.tuples(coords, coords), min_size=n, max_size=n)))
    graph = _graph(xy)
    n_mav = draw(st.integers(0, 6))
    leaders = {f"m{i}": f"u{draw(st.integers(0, n - 1))}" for i in range(n_mav)}
    if draw(st.booleans()):
        config = TeamFormationConfig(mode="auto", split_distance_m=draw(st.floats(0.0, 80.0)))
    else:
        config = TeamFormationConfig(mode="forced", forced_k=draw(st.integers(1, n)))
    return graph, leaders, config


@settings(max_examples=60, deadline=None)
@given(_fleets())
def test_every_agent_in_exactly_one_team_and_mavs_with_their_ugv(
    fleet: tuple[UgvGraph, dict[str, str], TeamFormationConfig],
) -> None:
    """Each UGV in one team, each MAV in its UGV's, 1 <= k <= n teams, none empty."""
    graph, leaders, config = fleet
    teams = form_teams(graph, leaders, config)
    listed = [a for names in teams.members.values() for a in names]
    assert sorted(listed) == sorted([*graph.ugv_ids, *leaders])
    assert len(listed) == len(set(listed))
    for mav, ugv in leaders.items():
        assert teams.team_of[mav] == teams.team_of[ugv]
    assert 1 <= teams.k <= len(graph.ugv_ids)
    assert all(any(a in graph.ugv_ids for a in names) for names in teams.members.values())
    if config.mode == "forced":
        assert teams.k == config.forced_k


def test_two_groups_far_apart_are_separated() -> None:
    """Unequal groups 60 m apart: two teams, exactly the groups (METIS alone balances)."""
    rng = np.random.default_rng(7)
    for n_a, n_b in ((3, 12), (6, 6), (1, 9)):
        graph = _two_groups(rng, n_a, n_b, 60.0)
        teams = form_teams(graph, {"m0": "u0", "m1": f"u{n_a}"}, AUTO)
        assert teams.k == 2
        first = {a for a, t in teams.team_of.items() if t == teams.team_of["u0"]}
        assert first == {f"u{i}" for i in range(n_a)} | {"m0"}


def test_identical_inputs_give_identical_teams() -> None:
    """Determinism: same graph and seed, same assignment."""
    rng = np.random.default_rng(11)
    xy = np.vstack([rng.normal(c, 3.0, (6, 2)) for c in ((0, 0), (40, 0), (0, 40), (40, 40))])
    leaders = {f"m{i}": f"u{2 * i}" for i in range(10)}
    runs = [form_teams(_graph(xy.copy()), dict(leaders), AUTO) for _ in range(3)]
    forced = [
        form_teams(_graph(xy), leaders, TeamFormationConfig(mode="forced", forced_k=5))
        for _ in range(3)
    ]
    assert runs[0] == runs[1] == runs[2]
    assert forced[0] == forced[1] == forced[2]
    assert runs[0].k == 4


def test_identical_positions_and_k_bounds() -> None:
    """All UGVs on one spot; k = 1 and k = n need no METIS and give the obvious teams."""
    graph = _graph(np.zeros((5, 2)))
    for k in range(1, 6):
        teams = form_teams(graph, {}, TeamFormationConfig(mode="forced", forced_k=k))
        assert teams.k == k
        assert sorted(len(m) for m in teams.members.values())[-1] == 5 - k + 1 or k == 1
    alone = form_teams(graph, {}, TeamFormationConfig(mode="forced", forced_k=5))
    assert all(len(m) == 1 for m in alone.members.values())
    assert form_teams(graph, {}, AUTO).k == 1  # nobody is far from anybody


def test_disconnected_graph() -> None:
    """UGVs with no path between groups (d = inf): D is inf, the groups split, no crash."""
    d = pair_distances([[0, 0], [1, 0], [2, 0], [3, 0], [4, 0]])
    d[:2, 2:] = d[2:, :2] = math.inf
    graph = UgvGraph(ugv_ids=("a", "b", "c", "d", "e"), distances_m=d)
    teams = form_teams(graph, {}, AUTO)
    assert teams.total_distance_m == math.inf
    assert teams.to_dict()["total_distance_m"] is None
    assert teams.k == 2 and teams.edge_cut == 0.0
    assert teams.team_of["a"] == teams.team_of["b"] != teams.team_of["c"]
    three = form_teams(graph, {}, TeamFormationConfig(mode="forced", forced_k=3))
    assert three.k == 3
    # A graph with no edge at all still gets k non-empty parts.
    none = UgvGraph(ugv_ids=("a", "b", "c"), distances_m=np.where(np.eye(3) > 0, 0.0, math.inf))
    assert form_teams(none, {}, TeamFormationConfig(mode="forced", forced_k=2)).k == 2


def test_no_ugvs_gives_no_teams() -> None:
    """An empty fleet: k = 0, nothing to assign."""
    empty = form_teams(_graph(np.zeros((0, 2))), {}, AUTO)
    assert (empty.k, empty.members, empty.team_of) == (0, {}, {})


# -- stable ids ------------------------------------------------------------------------------


def _clusters(rng: np.random.Generator, jitter_m: float = 0.0) -> npt.NDArray[np.float64]:
    base = np.vstack(
        [np.array(c) + np.arange(5)[:, None] * [0.8, 0.3] for c in ((0, 0), (50, 0), (0, 50))]
    )
    return base + rng.normal(0.0, jitter_m, base.shape) if jitter_m else base


def test_ids_stay_under_small_motion() -> None:
    """Iteration after iteration of small moves, every team keeps its id."""
    rng = np.random.default_rng(5)
    leaders = {"m0": "u0", "m1": "u7", "m2": "u12"}
    teams = form_teams(_graph(_clusters(rng)), leaders, AUTO)
    first = teams.team_of
    for _ in range(5):
        teams = form_teams(_graph(_clusters(rng, 0.3)), leaders, AUTO, previous=teams)
        assert teams.team_of == first
        assert teams.next_team_id == 3


def test_ids_follow_membership_not_metis_numbering() -> None:
    """A reordered fleet (METIS sees another vertex order) keeps the same team ids."""
    rng = np.random.default_rng(2)
    xy = _clusters(rng)
    ids = [f"u{i}" for i in range(len(xy))]
    before = form_teams(UgvGraph.from_positions(ids, xy), {}, AUTO)
    order = rng.permutation(len(xy))
    after = form_teams(
        UgvGraph.from_positions([ids[i] for i in order], xy[order]), {}, AUTO, previous=before
    )
    assert after.team_of == before.team_of


def test_split_gets_a_fresh_id_and_merge_keeps_the_larger_overlap() -> None:
    """A team that splits keeps its id on the larger part; ids are never reused."""
    together = _graph(np.array([[0, 0], [1, 0], [2, 0], [3, 0], [60, 0]], dtype=float))
    t0 = form_teams(together, {}, AUTO)
    assert t0.k == 2 and t0.team_of["u0"] == 0 and t0.team_of["u4"] == 1
    apart = _graph(np.array([[0, 0], [1, 0], [2, 0], [40, 40], [60, 0]], dtype=float))
    t1 = form_teams(apart, {}, AUTO, previous=t0)
    assert t1.team_of["u0"] == 0 and t1.team_of["u4"] == 1 and t1.team_of["u3"] == 2
    merged = form_teams(together, {}, TeamFormationConfig(), previous=t1)
    assert set(merged.members) == {0} and merged.next_team_id == 3
    again = form_teams(apart, {}, AUTO, previous=merged)
    assert sorted(again.members) == [0, 3, 4]  # 1 and 2 ended: never handed out again


# -- the partition against a brute-force oracle ----------------------------------------------


def _partitions(n: int, k: int) -> Iterator[tuple[int, ...]]:
    """Every partition of n vertices into exactly k non-empty parts (restricted growth)."""

    def grow(prefix: list[int], used: int) -> Iterator[tuple[int, ...]]:
        if len(prefix) == n:
            if used == k:
                yield tuple(prefix)
            return
        if k - used > n - len(prefix):
            return
        for part in range(min(used + 1, k)):
            yield from grow([*prefix, part], max(used, part + 1))

    yield from grow([], 0)


#: METIS is a heuristic. Measured (benchmarks/bench_teams.py --oracle, 3000 instances of
#: this kind): METIS alone is optimal on about 70% and as bad as 5e7 times the minimum; with
#: the local search of MetisPartitioner optimal on all 3000. The assertion allows 1% slack
#: and 1% of instances off the optimum.
ORACLE_FACTOR = 1.01
ORACLE_EXACT_SHARE = 0.99


def test_cut_is_near_the_brute_force_minimum_on_tiny_graphs() -> None:
    """n <= 7: the partition's cut is within ORACLE_FACTOR of the best k-partition."""
    rng = np.random.default_rng(1)
    partitioner = MetisPartitioner()
    ratios = []
    for _ in range(600):
        n = int(rng.integers(2, 8))
        k = int(rng.integers(2, n + 1))
        groups = rng.integers(0, 3, n)
        xy = rng.normal(0.0, 1.5, (n, 2)) + groups[:, None] * float(rng.choice([1, 3, 10, 30]))
        weights = metis_weights(pair_distances(xy))
        best = min(cut_weight(weights, p) for p in _partitions(n, k))
        labels = partitioner.partition(weights, k)
        assert sorted(set(labels.tolist())) == list(range(k))
        ratios.append(cut_weight(weights, labels) / best)
    assert max(ratios) <= ORACLE_FACTOR
    assert np.mean(np.array(ratios) <= 1.0 + 1e-12) >= ORACLE_EXACT_SHARE


def test_oracle_enumeration_is_complete() -> None:
    """The oracle enumerates S(n, k) partitions (Stirling numbers of the second kind)."""
    assert len(list(_partitions(7, 3))) == 301
    assert len(list(_partitions(5, 5))) == 1
    assert len(set(_partitions(6, 2))) == 31


# -- bad input -------------------------------------------------------------------------------


def test_bad_input_gets_specific_errors() -> None:
    """NaN positions, negative thresholds, k < 1, k > n, unknown UGVs: CoordinatorErrors."""
    with pytest.raises(TeamError, match=r"positions_m\[1\] must be finite, got \(nan, 0.0\)"):
        _graph(np.array([[0.0, 0.0], [math.nan, 0.0]]))
    with pytest.raises(
        TeamError, match="total_distance_threshold_m must be a finite number >= 0, got -1"
    ):
        TeamFormationConfig(mode="auto", total_distance_threshold_m=-1.0)
    with pytest.raises(TeamError, match="split_distance_m must be a finite number >= 0, got -2"):
        TeamFormationConfig(mode="auto", split_distance_m=-2.0)
    with pytest.raises(TeamError, match="forced_k must be an integer >= 1, got 0"):
        TeamFormationConfig(mode="forced", forced_k=0)
    with pytest.raises(TeamError, match="forced_k is only for mode 'forced'"):
        TeamFormationConfig(mode="auto", forced_k=2)
    with pytest.raises(TeamError, match="mode must be one of"):
        TeamFormationConfig(mode="sometimes")
    graph = _graph([[0, 0], [5, 0]])
    with pytest.raises(TeamError, match="forced k = 3 teams needs at least 3 UGVs, got 2"):
        form_teams(graph, {}, TeamFormationConfig(mode="forced", forced_k=3))
    with pytest.raises(TeamError, match="MAV 'm0' follows 'u9', which is not a UGV of this graph"):
        form_teams(graph, {"m0": "u9"}, AUTO)
    with pytest.raises(TeamError, match="'u1' is listed both as a UGV and as a MAV"):
        form_teams(graph, {"u1": "u0"}, AUTO)
    with pytest.raises(TeamError, match="k must be between 1 and the number of vertices 2, got 0"):
        MetisPartitioner().partition(graph.integer_weights, 0)
    with pytest.raises(TeamError, match="length_scale_m must be a finite number > 0, got 0"):
        UgvGraph(ugv_ids=("a",), distances_m=np.zeros((1, 1)), length_scale_m=0.0)
    with pytest.raises(TeamError, match="ugv_ids must be unique"):
        UgvGraph.from_positions(["a", "a"], [[0, 0], [1, 1]])
    with pytest.raises(TeamError, match="positions_m gives 2 positions for 3 UGVs"):
        UgvGraph.from_positions(["a", "b", "c"], [[0, 0], [1, 1]])
    with pytest.raises(TeamError, match="path length from UGV 0 to UGV 1 must be >= 0 or inf"):
        pair_distances(
            [[0, 0], [1, 0]], visible=np.eye(2, dtype=bool), path_lengths_m=np.full((2, 2), np.nan)
        )
    with pytest.raises(TeamError, match="lies off the 100 x 100 grid"):
        geometry, cells = _walled_map()
        ugv_visibility(cells == OCCUPIED, geometry, [[50.0, 1.0]])
    assert issubclass(TeamError, CoordinatorError)


def test_assignment_checks_itself_and_serialises() -> None:
    """TeamAssignment refuses inconsistent members; to_dict lists teams by id."""
    with pytest.raises(TeamError, match="team_of and members must list the same agents"):
        TeamAssignment(
            team_of={"u0": 1}, members={0: ("u0",)}, total_distance_m=0.0, k=1, reason="off"
        )
    with pytest.raises(TeamError, match="reason must be one of"):
        TeamAssignment(team_of={}, members={}, total_distance_m=0.0, k=0, reason="why not")
    teams = form_teams(_graph([[0, 0], [50, 0]]), {"m0": "u1"}, AUTO)
    assert teams.to_dict()["teams"] == {"0": ["u0"], "1": ["u1", "m0"]}
    assert teams.to_dict()["reason"] == "auto k"


def test_part_minima_are_argmins_first_minimum_per_part() -> None:
    """The vectorised per-part minima give what a loop of argmin over each part gives (the
    lowest vertex among ties), on random labels and costs with many ties."""
    from coordinator.team_partition import _part_minima

    rng = np.random.default_rng(5)
    for _ in range(300):
        n = int(rng.integers(2, 40))
        k = int(rng.integers(1, n + 1))
        labels = rng.integers(0, k, n)
        labels[:k] = np.arange(k)
        cost = rng.integers(0, 4, (n, int(rng.integers(1, 6))))
        order = np.lexsort((np.arange(n), labels))
        least, who = _part_minima(cost, order, np.searchsorted(labels[order], np.arange(k)), labels)
        for part in range(k):
            idx = np.flatnonzero(labels == part)
            pick = idx[np.argmin(cost[idx], axis=0)]
            assert np.array_equal(who[part], pick)
            assert np.array_equal(least[part], cost[pick, np.arange(cost.shape[1])])
