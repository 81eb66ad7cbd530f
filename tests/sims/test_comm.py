"""The communication model: the --comm grammar, links by range and sight, seeded loss."""

from __future__ import annotations

import itertools
import math
import threading

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol import codec
from protocol.grid import GridGeometry
from protocol.messages import AgentStatus, CoordStatus, Pose, Report
from sims.comm import (
    MAX_SEND_RECORDS,
    CommError,
    CommModel,
    CommSpec,
    CommSpecError,
    PositionBoard,
    message_id,
)

# -- the grammar ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "spec"),
    [
        ("ideal", CommSpec()),
        (" ideal ", CommSpec()),
        ("range:8", CommSpec(range_m=8.0)),
        ("range:8,loss:0.1", CommSpec(range_m=8.0, loss=0.1)),
        ("range:8,los,loss:0.1", CommSpec(range_m=8.0, los=True, loss=0.1)),
        ("loss:0.1, los ,range:2.5", CommSpec(range_m=2.5, los=True, loss=0.1)),
        ("los", CommSpec(los=True)),
        ("loss:0.25", CommSpec(loss=0.25)),
        ("loss:0", CommSpec()),
        ("range:1e3", CommSpec(range_m=1000.0)),
    ],
)
def test_specs_parse(text: str, spec: CommSpec) -> None:
    """Every form of the grammar reads as the spec it names, options in any order."""
    assert CommSpec.parse(text) == spec


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "is 'ideal' or options"),
        ("   ", "is 'ideal' or options"),
        ("range:-3", r"range must be a finite number of metres > 0, got -3"),
        ("range:0", r"range must be .* > 0, got 0"),
        ("range:nan", "range in 'range:nan' must be a number, got NaN"),
        ("range:inf", "range must be a finite number"),
        ("range:", "range in 'range:' needs a number"),
        ("range:eight", "needs a number, e.g. range:8, got 'range:eight'"),
        ("loss:1", r"loss must be a probability in \[0, 1\)"),
        ("loss:1.5", r"loss must be a probability in \[0, 1\)"),
        ("loss:-0.1", r"loss must be a probability in \[0, 1\)"),
        ("loss:nan", "loss in 'loss:nan' must be a number, got NaN"),
        ("range:8,speed:3", "unknown word 'speed:3'"),
        ("Range:8", "unknown word 'Range:8'"),
        ("range:8,,loss:0.1", "unknown word ''"),
        ("range:8,range:9", "range is given twice"),
        ("los,los", "los is given twice"),
        ("los:3", "los takes no value"),
        ("ideal,loss:0.1", "'ideal' takes no other options"),
    ],
)
def test_bad_specs_say_what_is_wrong(text: str, match: str) -> None:
    """A string off the grammar is refused with an error naming the fault."""
    with pytest.raises(CommSpecError, match=match):
        CommSpec.parse(text)


@given(
    range_m=st.none() | st.floats(min_value=1e-3, max_value=1e6),
    los=st.booleans(),
    loss=st.just(0.0) | st.floats(min_value=0.0, max_value=0.999),
)
def test_the_canonical_string_parses_back(range_m: float | None, los: bool, loss: float) -> None:
    """parse(str(spec)) == spec for every valid spec."""
    spec = CommSpec(range_m=range_m, los=los, loss=loss)
    assert CommSpec.parse(str(spec)) == spec
    assert (str(spec) == "ideal") == spec.ideal


# -- links ----------------------------------------------------------------------------------


def _walled_grid() -> tuple[np.ndarray, GridGeometry]:
    """10 x 10 cells of 1 m; a wall on column 5 with a door at row 8."""
    blocked = np.zeros((10, 10), dtype=bool)
    blocked[:, 5] = True
    blocked[8, 5] = False
    return blocked, GridGeometry(width=10, height=10, resolution_m=1.0)


def test_range_links_are_up_within_range_and_symmetric() -> None:
    """Up at distance <= R (R itself included), down beyond, the same both ways."""
    model = CommModel(CommSpec(range_m=5.0), seed=0)
    assert model.link_up((0.0, 0.0), (3.0, 4.0))  # exactly 5 m
    assert not model.link_up((0.0, 0.0), (3.0, 4.001))
    assert not model.link_up((3.0, 4.001), (0.0, 0.0))
    assert model.link_up((1.0, 1.0), (1.0, 1.0))


def test_an_unplaced_end_is_out_of_reach_unless_links_ignore_positions() -> None:
    """With range or sight a link to an unknown position is down; without, always up."""
    assert not CommModel(CommSpec(range_m=5.0), seed=0).link_up(None, (0.0, 0.0))
    assert CommModel(CommSpec(loss=0.5), seed=0).link_up(None, None)
    assert CommModel(CommSpec(), seed=0).link_up(None, None)


def test_walls_cut_line_of_sight_and_doors_let_it_through() -> None:
    """With los, a wall between the ends downs the link; a straight view through a door,
    or no wall at all, leaves it up; range still applies on top."""
    blocked, geo = _walled_grid()
    model = CommModel(CommSpec(los=True), seed=0, blocked=blocked, geometry=geo)
    west, east = (2.5, 2.5), (8.5, 2.5)
    assert not model.link_up(west, east)
    assert not model.link_up(east, west)
    assert model.link_up((2.5, 8.5), (8.5, 8.5))  # along the row of the door
    assert model.link_up((0.5, 0.5), (3.5, 9.5))  # same side of the wall
    ranged = CommModel(CommSpec(range_m=4.0, los=True), seed=0, blocked=blocked, geometry=geo)
    assert not ranged.link_up((2.5, 8.5), (8.5, 8.5))  # in sight, 6 m apart
    assert ranged.link_up((3.5, 8.5), (6.5, 8.5))


def test_line_of_sight_agrees_with_the_grid_visibility_oracle() -> None:
    """Link by link on a random grid, the model says what line_of_sight says for the cells."""
    from coordinator.visibility import line_of_sight

    rng = np.random.default_rng(3)
    blocked = rng.random((12, 15)) < 0.2
    geo = GridGeometry(width=15, height=12, resolution_m=0.5, origin_x_m=-2.0)
    model = CommModel(CommSpec(los=True), seed=0, blocked=blocked, geometry=geo)
    free = np.argwhere(~blocked)
    for _ in range(200):
        (ay, ax), (by, bx) = free[rng.integers(len(free), size=2)]
        a, b = geo.cell_to_world(int(ax), int(ay)), geo.cell_to_world(int(bx), int(by))
        lo, hi = sorted([(int(ax), int(ay)), (int(bx), int(by))])
        oracle = bool(line_of_sight(blocked, [lo], [hi], range_cells=100.0)[0, 0])
        assert model.link_up(a, b) == oracle == model.link_up(b, a)


def test_an_end_off_the_grid_or_in_a_wall_is_out_of_sight() -> None:
    """Line of sight from outside the grid or from inside a wall cell is none."""
    blocked, geo = _walled_grid()
    model = CommModel(CommSpec(los=True), seed=0, blocked=blocked, geometry=geo)
    assert not model.link_up((-1.0, 2.5), (1.5, 2.5))
    assert not model.link_up((5.5, 2.5), (6.5, 2.5))


def test_a_model_refuses_what_it_cannot_use() -> None:
    """los without a grid, a grid of the wrong shape or type, a bad seed: specific errors."""
    blocked, geo = _walled_grid()
    with pytest.raises(CommError, match="needs the blocked grid and its geometry"):
        CommModel(CommSpec(los=True), seed=0)
    with pytest.raises(CommError, match=r"shape \(10, 10\)"):
        CommModel(CommSpec(los=True), seed=0, blocked=blocked[:, :4], geometry=geo)
    with pytest.raises(CommError, match="bool array"):
        CommModel(CommSpec(los=True), seed=0, blocked=blocked.astype(np.int8), geometry=geo)
    with pytest.raises(CommError, match="seed must be an integer >= 0, got -1"):
        CommModel(CommSpec(), seed=-1)


# -- loss -----------------------------------------------------------------------------------


def _losses(model: CommModel, n: int, *, copies: bool = False) -> list[bool]:
    """Fates of n distinct messages (or of n copies of one message)."""
    if copies:
        mid = message_id(b"the same order")
        return [model.lost("coord", "ugv1", "tandem/f/agent/ugv1/assign", mid, c) for c in range(n)]
    return [
        model.lost("ugv1", "coord", "tandem/f/agent/ugv1/map", message_id(i.to_bytes(4)), 0)
        for i in range(n)
    ]


@pytest.mark.parametrize("loss", [0.02, 0.1, 0.5, 0.9])
@pytest.mark.parametrize("seed", [0, 7])
def test_the_loss_rate_is_p(loss: float, seed: int) -> None:
    """Over many messages the share lost is P within 5 binomial standard deviations
    (distinct messages, and copies of one message alike)."""
    n = 20_000
    model = CommModel(CommSpec(loss=loss), seed=seed)
    tolerance = 5 * math.sqrt(n * loss * (1 - loss))
    for copies in (False, True):
        lost = sum(_losses(model, n, copies=copies))
        assert abs(lost - n * loss) <= tolerance, (copies, lost, n * loss)


def test_losses_are_independent_of_the_message_before() -> None:
    """A lost message does not make the next one more likely lost (P(lost | lost) ~ P)."""
    n, loss = 40_000, 0.3
    fates = _losses(CommModel(CommSpec(loss=loss), seed=1), n)
    after_lost = [b for a, b in itertools.pairwise(fates) if a]
    m = len(after_lost)
    assert abs(sum(after_lost) - m * loss) <= 5 * math.sqrt(m * loss * (1 - loss))


def test_losses_are_reproducible_by_seed_and_differ_between_seeds() -> None:
    """The same seed gives the same fates in a fresh model; another seed other fates."""
    spec = CommSpec(loss=0.3)
    first = _losses(CommModel(spec, seed=5), 2000)
    assert _losses(CommModel(spec, seed=5), 2000) == first
    assert _losses(CommModel(spec, seed=6), 2000) != first


def test_every_name_of_a_message_changes_its_draw() -> None:
    """Sender, receiver, key, message and copy each enter the draw (the pair is directed)."""
    model = CommModel(CommSpec(loss=0.5), seed=0)
    mid = message_id(b"m")
    base = model.draw("a", "b", "k", mid, 0)
    variants = [
        model.draw("b", "a", "k", mid, 0),
        model.draw("a", "c", "k", mid, 0),
        model.draw("a", "b", "k2", mid, 0),
        model.draw("a", "b", "k", message_id(b"n"), 0),
        model.draw("a", "b", "k", mid, 1),
        CommModel(CommSpec(loss=0.5), seed=1).draw("a", "b", "k", mid, 0),
    ]
    assert all(0.0 <= v < 1.0 for v in [base, *variants])
    assert base not in variants


def test_no_loss_loses_nothing() -> None:
    """With loss 0 no message is lost, whatever its draw."""
    assert not any(_losses(CommModel(CommSpec(range_m=3.0), seed=0), 5000))


# -- the position board ---------------------------------------------------------------------


def test_newer_positions_replace_older_ones_and_late_ones_do_not() -> None:
    """An arrived position with an older stamp than the board's is ignored; an own put
    (authoritative) always replaces."""
    board = PositionBoard({"coord": (0.0, 0.0)})
    assert board.place("ugv1", 1.0, 1.0, stamp_s=5.0, authoritative=False)
    assert not board.place("ugv1", 9.0, 9.0, stamp_s=4.0, authoritative=False)
    assert board.position("ugv1") == (1.0, 1.0)
    assert board.place("ugv1", 2.0, 2.0, stamp_s=0.0)  # a restarted vehicle's own put
    assert board.position("ugv1") == (2.0, 2.0)
    assert board.positions() == {"coord": (0.0, 0.0), "ugv1": (2.0, 2.0)}
    assert board.position("ugv9") is None
    with pytest.raises(CommError, match="must be finite"):
        board.place("ugv1", math.nan, 0.0)


def test_the_board_reads_positions_off_poses_statuses_and_reports() -> None:
    """Pose, AgentStatus and Report place their agent; other messages and garbage do not."""
    board = PositionBoard()
    board.observe(codec.encode(Pose(agent_id="ugv1", stamp_s=1.0, x_m=1.0, y_m=2.0)))
    status = AgentStatus(
        agent_id="ugv2", kind="ugv", state="ready", epoch=1, stamp_s=0.0, x_m=3.0, y_m=4.0
    )
    board.observe(codec.encode(status))
    report = Report(
        iteration=0,
        agent_id="mav1",
        epoch=1,
        outcome="reached",
        distance_m=1.0,
        total_distance_m=1.0,
        last_map_seq=0,
        x_m=5.0,
        y_m=6.0,
        stamp_s=2.0,
    )
    board.observe(codec.encode(report))
    assert not board.observe(codec.encode(CoordStatus(iteration=0, state="running")))
    assert not board.observe(b"\x00not msgpack")
    assert board.positions() == {"ugv1": (1.0, 2.0), "ugv2": (3.0, 4.0), "mav1": (5.0, 6.0)}


def test_listeners_hear_moves_only() -> None:
    """A listener is told of a change of position, not of the same position again."""
    board, moves = PositionBoard(), list[str]()
    board.add_listener(moves.append)
    board.place("ugv1", 1.0, 1.0)
    board.place("ugv1", 1.0, 1.0, stamp_s=3.0)
    board.place("ugv1", 2.0, 1.0)
    board.remove_listener(moves.append)
    board.place("ugv1", 3.0, 1.0)
    assert moves == ["ugv1", "ugv1"]


def test_sends_remember_where_everyone_was_and_forget_the_oldest() -> None:
    """note_send keeps the positions of the moment; later moves do not change it; the
    board keeps the last MAX_SEND_RECORDS sends."""
    board = PositionBoard({"coord": (0.0, 0.0), "ugv1": (1.0, 0.0)})
    mid = message_id(b"delta")
    board.note_send("k", mid, "ugv1")
    board.place("ugv1", 50.0, 0.0)
    record = board.sent("k", mid)
    assert record is not None and record.sender == "ugv1"
    assert record.positions == {"coord": (0.0, 0.0), "ugv1": (1.0, 0.0)}
    for i in range(MAX_SEND_RECORDS):
        board.note_send("k", message_id(i.to_bytes(4)), "ugv1")
    assert board.sent("k", mid) is None
    assert board.sent("k", message_id((MAX_SEND_RECORDS - 1).to_bytes(4))) is not None


def test_the_board_takes_concurrent_writers() -> None:
    """Threads placing their own endpoints at once leave each at its last position."""
    board = PositionBoard()

    def walk(name: str) -> None:
        for i in range(2000):
            board.place(name, float(i), 0.0, stamp_s=float(i), authoritative=False)

    threads = [threading.Thread(target=walk, args=(f"ugv{k}",)) for k in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert board.positions() == {f"ugv{k}": (1999.0, 0.0) for k in range(4)}
