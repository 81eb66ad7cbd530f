"""CommPort: one receiver's bus under the communication model, against FakePort."""

from __future__ import annotations

import pytest

from protocol import codec, keys
from protocol.loop import OwnerLoop
from protocol.messages import Pose
from protocol.port import BusPort, Envelope, Inbox
from sims.comm import CommModel, CommSpec, PositionBoard, message_id
from sims.comm_port import MAX_COUNTED_SENDERS, OTHER, CommPort, default_sender
from tests.protocol.fake_port import FakePort

FLEET = "f"
COORD_MAP = keys.coord_key(FLEET, "map")
COORD_SNAPSHOT = keys.coord_key(FLEET, "map/snapshot")


def _port(
    spec: str,
    endpoint: str,
    where: dict[str, tuple[float, float]],
    *,
    seed: int = 0,
    board: PositionBoard | None = None,
    presence: bool = True,
    inner: FakePort | None = None,
) -> tuple[CommPort, FakePort, PositionBoard]:
    fake = inner if inner is not None else FakePort(zid=f"z{endpoint}")
    board = board if board is not None else PositionBoard(where)
    model = CommModel(CommSpec.parse(spec), seed=seed)
    port = CommPort(fake, endpoint=endpoint, model=model, board=board, presence=presence)
    _as_port(port)  # mypy checks that a CommPort is a BusPort
    return port, fake, board


def _as_port(port: BusPort) -> BusPort:
    return port


def _pose(agent: str, x: float, stamp: float = 1.0) -> bytes:
    return codec.encode(Pose(agent_id=agent, stamp_s=stamp, x_m=x, y_m=0.0))


def test_a_receiver_out_of_range_gets_nothing() -> None:
    """Out of range of the coordinator, an agent gets none of its samples; each is counted
    against the coordinator as a down link."""
    port, fake, _ = _port("range:10", "ugv1", {"coord": (0.0, 0.0), "ugv1": (20.0, 0.0)})
    inbox = Inbox()
    port.subscribe(COORD_MAP, inbox, "map")
    port.subscribe(keys.agent_key(FLEET, "ugv1", "assign"), inbox, "assign")
    for i in range(5):
        fake.deliver(COORD_MAP, b"m%d" % i)
        fake.deliver(keys.agent_key(FLEET, "ugv1", "assign"), b"a%d" % i)
    assert inbox.drain() == []
    assert port.dropped == {"coord": 10}
    assert port.causes == {"down": 10}
    assert port.by_stream == {"map": 5, "assign": 5}


def test_a_receiver_in_range_without_loss_gets_everything_in_order() -> None:
    """In range with loss 0, every sample arrives, unchanged and in order, none counted."""
    where = {"coord": (0.0, 0.0), "ugv1": (3.0, 0.0), "ugv2": (0.0, 9.0)}
    port, fake, _ = _port("range:10,loss:0", "coord", where)
    inbox = Inbox()
    port.subscribe(keys.all_agents_key(FLEET, "map"), inbox, "map")
    sent = [(keys.agent_key(FLEET, f"ugv{1 + i % 2}", "map"), b"d%d" % i) for i in range(20)]
    for key, payload in sent:
        fake.deliver(key, payload)
    assert [(e.key, e.payload) for e in inbox.drain()] == sent
    assert not port.dropped and not port.causes


def test_drops_are_counted_by_sender_and_match_the_model() -> None:
    """With loss, exactly the samples the model loses are missing, and each sender's count
    is how many of its samples went (the oracle: the model asked message by message)."""
    where = {"coord": (0.0, 0.0), "ugv1": (1.0, 0.0), "ugv2": (2.0, 0.0), "ugv3": (3.0, 0.0)}
    port, fake, _ = _port("loss:0.3", "coord", where, seed=11)
    inbox = Inbox()
    port.subscribe(keys.all_agents_key(FLEET, "report"), inbox, "report")
    expected_kept, expected_dropped = [], {"ugv1": 0, "ugv2": 0, "ugv3": 0}
    for i in range(300):
        agent = f"ugv{1 + i % 3}"
        key, payload = keys.agent_key(FLEET, agent, "report"), b"r%d" % i
        fake.deliver(key, payload)
        if port.model.lost(agent, "coord", key, message_id(payload), 0):
            expected_dropped[agent] += 1
        else:
            expected_kept.append(payload)
    assert [e.payload for e in inbox.drain()] == expected_kept
    assert dict(port.dropped) == expected_dropped
    assert port.causes["lost"] == sum(expected_dropped.values()) > 0


def test_copies_of_one_message_each_get_their_own_draw() -> None:
    """The k-th copy of the same payload meets the model's k-th draw, so a re-sent order
    gets through even if its first copy was lost; a fresh port repeats the same fates."""
    where = {"coord": (0.0, 0.0), "ugv1": (1.0, 0.0)}
    key, payload = keys.agent_key(FLEET, "ugv1", "assign"), b"order 7"
    fates = []
    for _ in range(2):
        port, fake, _ = _port("loss:0.5", "ugv1", where, seed=2)
        inbox = Inbox()
        port.subscribe(key, inbox, "assign")
        got = []
        for _copy in range(40):
            fake.deliver(key, payload)
            got.append(bool(inbox.drain()))
        fates.append(got)
    oracle = [not port.model.lost("coord", "ugv1", key, message_id(payload), c) for c in range(40)]
    assert fates[0] == fates[1] == oracle
    assert any(oracle) and not all(oracle)


def test_ideal_is_transparent() -> None:
    """Under 'ideal' the owner's inbox gets exactly what it gets without the wrapper
    (same envelopes, same order), queries answer the same and puts go out the same."""

    def run(wrap: bool) -> tuple[list[Envelope], list[bytes], list[tuple[str, bytes]]]:
        fake = FakePort(answer=lambda selector: [b"snap", b"shot"])
        port = (
            _port("ideal", "ugv1", {}, inner=fake)[0] if wrap else fake  # nobody placed
        )
        inbox = Inbox()
        port.subscribe(COORD_MAP, inbox, "map")
        port.subscribe(keys.agent_key(FLEET, "ugv1", "assign"), inbox, "assign")
        port.watch_liveliness(keys.alive_pattern(FLEET, "coordinator"), inbox, "alive")
        port.serve(keys.agent_resync_key(FLEET, "ugv1"), inbox, "resync")
        token = keys.alive_key(FLEET, "coordinator", keys.COORD_ID, "zc")
        fake.join(token)
        for i in range(30):
            fake.deliver(COORD_MAP, b"m%d" % i)
            fake.deliver(keys.agent_key(FLEET, "ugv1", "assign"), b"a%d" % i)
        fake.ask(keys.agent_resync_key(FLEET, "ugv1"))
        fake.leave(token)
        port.put(keys.agent_key(FLEET, "ugv1", "pose"), _pose("ugv1", 1.0), "pose")
        port.publisher(keys.agent_key(FLEET, "ugv1", "map"), "map").put(b"delta")
        replies = port.query(COORD_SNAPSHOT, timeout_s=1.0)
        return inbox.drain(), replies, fake.puts

    plain, wrapped = run(False), run(True)
    envelopes = [(e.tag, e.kind, e.key, e.payload) for e in wrapped[0]]
    assert envelopes == [(e.tag, e.kind, e.key, e.payload) for e in plain[0]]
    assert len(envelopes) == 63
    assert wrapped[1:] == plain[1:]


def test_a_message_is_judged_where_it_was_sent_from() -> None:
    """A delta put in range, then the pose of a move out of range: the delta arrives
    (judged as it left), the pose does not; a sample no wrapped port put is judged now."""
    board = PositionBoard({"coord": (0.0, 0.0), "ugv1": (2.0, 0.0)})
    agent, _, _ = _port("range:10", "ugv1", {}, board=board)
    coord, coord_fake, _ = _port("range:10", "coord", {}, board=board)
    inbox = Inbox()
    coord.subscribe(keys.all_agents_key(FLEET, "map"), inbox, "map")
    coord.subscribe(keys.all_agents_key(FLEET, "pose"), inbox, "pose")
    k_map, k_pose = keys.agent_key(FLEET, "ugv1", "map"), keys.agent_key(FLEET, "ugv1", "pose")
    agent.put(k_map, b"delta seen on the way", "map")
    agent.put(k_pose, _pose("ugv1", 30.0), "pose")
    assert board.position("ugv1") == (30.0, 0.0)
    coord_fake.deliver(k_map, b"delta seen on the way")  # delivered after the move
    coord_fake.deliver(k_pose, _pose("ugv1", 30.0))
    coord_fake.deliver(k_map, b"a delta from no wrapped port")
    assert [e.payload for e in inbox.drain()] == [b"delta seen on the way"]
    assert coord.dropped == {"ugv1": 2}


def test_a_query_to_an_unreachable_replier_is_not_asked() -> None:
    """Out of range, a query answers nothing at once and never reaches the bus."""
    port, fake, _ = _port("range:5", "ugv1", {"coord": (0.0, 0.0), "ugv1": (9.0, 0.0)})
    fake.answer = lambda selector: [b"snapshot"]
    assert port.query(COORD_SNAPSHOT, timeout_s=5.0) == []
    assert fake.queries == []
    assert port.dropped == {"coord": 1} and port.causes == {"down": 1}
    assert port.by_stream == {"snapshot": 1}


def test_lost_replies_are_dropped_and_counted() -> None:
    """In range with loss, exactly the replies the model loses are missing."""
    where = {"coord": (0.0, 0.0), "ugv1": (1.0, 0.0)}
    port, fake, _ = _port("range:5,loss:0.4", "ugv1", where, seed=4)
    replies = [b"reply %d" % i for i in range(200)]
    fake.answer = lambda selector: replies
    kept = port.query(COORD_SNAPSHOT, timeout_s=1.0)
    oracle = [
        r for r in replies if not port.model.lost("coord", "ugv1", COORD_SNAPSHOT, message_id(r), 0)
    ]
    assert kept == oracle and fake.queries == [COORD_SNAPSHOT]
    assert port.dropped == {"coord": len(replies) - len(kept)} and 0 < len(kept) < 200


def test_tokens_follow_the_link_state() -> None:
    """An agent's token is shown while it is in reach, withdrawn when it moves out and shown
    again when it comes back; the coordinator's loop sees it leave and return."""
    port, fake, board = _port("range:10", "coord", {"coord": (0.0, 0.0), "ugv1": (1.0, 0.0)})
    loop = OwnerLoop(port, name="coord", poll_s=0.001)
    joins, drops = list[str](), list[str]()
    loop.watch(keys.alive_pattern(FLEET, "agent"), on_join=joins.append, on_drop=drops.append)
    token = keys.alive_key(FLEET, "agent", "ugv1", "z1")
    fake.join(token)
    loop.drain()
    assert loop.presence.alive("ugv1")
    board.place("ugv1", 25.0, 0.0)
    loop.drain()
    assert not loop.presence.alive("ugv1") and drops == ["ugv1"]
    board.place("ugv1", 26.0, 0.0)  # still out: nothing more
    board.place("ugv1", 5.0, 0.0)
    loop.drain()
    assert loop.presence.alive("ugv1") and joins == ["ugv1", "ugv1"]
    assert port.outages == {"ugv1": 1}
    board.place("ugv1", 25.0, 0.0)
    fake.leave(token)  # the session ends while out of reach: no second "gone"
    loop.drain()
    assert drops == ["ugv1", "ugv1"]


def test_an_agent_that_drives_out_of_reach_loses_the_coordinator() -> None:
    """The agent's own pose put moves it; its loop sees the coordinator's token go."""
    port, fake, _ = _port("range:10", "ugv1", {"coord": (0.0, 0.0), "ugv1": (1.0, 0.0)})
    loop = OwnerLoop(port, name="ugv1", poll_s=0.001)
    loop.watch(keys.alive_pattern(FLEET, "coordinator"))
    fake.join(keys.alive_key(FLEET, "coordinator", keys.COORD_ID, "zc"))
    loop.drain()
    assert loop.presence.alive(keys.COORD_ID)
    port.put(keys.agent_key(FLEET, "ugv1", "pose"), _pose("ugv1", 40.0), "pose")
    loop.drain()
    assert not loop.presence.alive(keys.COORD_ID)


def test_presence_off_passes_tokens_untouched() -> None:
    """With presence=False an out-of-reach token is still shown."""
    port, fake, _ = _port(
        "range:10", "coord", {"coord": (0.0, 0.0), "ugv1": (50.0, 0.0)}, presence=False
    )
    inbox = Inbox()
    port.watch_liveliness(keys.alive_pattern(FLEET, "agent"), inbox, "alive")
    fake.join(keys.alive_key(FLEET, "agent", "ugv1", "z1"))
    assert [e.kind for e in inbox.drain()] == ["alive"]


def test_unattributed_and_own_samples_pass_and_unplaced_ends_drop() -> None:
    """A key naming no sender passes (counted as unattributed), a sample of the receiver's
    own key passes, and one from an endpoint never placed is dropped as unplaced."""
    port, fake, _ = _port("range:10", "ugv1", {"coord": (0.0, 0.0), "ugv1": (50.0, 0.0)})
    inbox = Inbox()
    port.subscribe("other/**", inbox, "other")
    port.subscribe(keys.all_agents_key(FLEET, "status"), inbox, "status")
    fake.deliver("other/thing", b"x")
    fake.deliver(keys.agent_key(FLEET, "ugv1", "status"), b"mine")
    fake.deliver(keys.agent_key(FLEET, "ugv7", "status"), b"theirs")
    assert [e.payload for e in inbox.drain()] == [b"x", b"mine"]
    assert port.unattributed == 1
    assert port.dropped == {"ugv7": 1} and port.causes == {"unplaced": 1}


def test_the_drop_counter_is_bounded() -> None:
    """Past MAX_COUNTED_SENDERS distinct senders, further ones count under OTHER."""
    port, fake, _ = _port("range:1", "coord", {"coord": (0.0, 0.0)})
    inbox = Inbox()
    port.subscribe(keys.all_agents_key(FLEET, "map"), inbox, "map")
    for i in range(MAX_COUNTED_SENDERS + 10):
        fake.deliver(keys.agent_key(FLEET, f"a{i}", "map"), b"d")
    assert len(port.dropped) == MAX_COUNTED_SENDERS + 1
    assert port.dropped[OTHER] == 10
    assert port.dropped.total() == MAX_COUNTED_SENDERS + 10


def test_observed_keys_feed_the_board_only() -> None:
    """A key expression given as ``observe`` moves endpoints on the board, and delivers
    nothing to any owner."""
    board = PositionBoard({"coord": (0.0, 0.0)})
    fake = FakePort()
    model = CommModel(CommSpec.parse("range:10"), seed=0)
    CommPort(
        fake,
        endpoint="ugv1",
        model=model,
        board=board,
        observe=[keys.all_agents_key(FLEET, "pose")],
    )
    assert fake.deliver(keys.agent_key(FLEET, "ugv2", "pose"), _pose("ugv2", 7.0)) == 1
    assert board.position("ugv2") == (7.0, 0.0)


@pytest.mark.parametrize(
    ("key", "sender"),
    [
        ("tandem/f/agent/ugv1/map", "ugv1"),
        ("tandem/f/agent/ugv1/pose", "ugv1"),
        ("tandem/f/agent/ugv1/map/resync", "ugv1"),
        ("tandem/f/agent/ugv1/assign", keys.COORD_ID),
        ("tandem/f/agent/ugv1/route", keys.COORD_ID),
        ("tandem/f/coord/map/snapshot", keys.COORD_ID),
        ("tandem/f/alive/agent/mav2/zz", "mav2"),
        ("tandem/f/alive/coordinator/coord/zz", keys.COORD_ID),
        ("tandem/f/agent/*/map/resync", None),
        ("tandem/f", None),
        ("elsewhere/f/agent/ugv1/map", None),
    ],
)
def test_senders_follow_the_key_layout(key: str, sender: str | None) -> None:
    """default_sender names who puts on each key of protocol.keys' layout."""
    assert default_sender(key) == sender


def test_a_frozen_board_judges_links_from_where_everyone_stood_at_the_freeze() -> None:
    """After a freeze, a sender that drove out of range still reaches the receiver, and one
    that drove into range does not, until the next freeze."""
    where = {"coord": (0.0, 0.0), "ugv1": (3.0, 0.0), "ugv2": (30.0, 0.0)}
    port, fake, board = _port("range:10", "coord", where)
    board.freeze()
    inbox = Inbox()
    port.subscribe(keys.all_agents_key(FLEET, "map"), inbox, "map")
    board.place("ugv1", 40.0, 0.0)
    board.place("ugv2", 1.0, 0.0)
    fake.deliver(keys.agent_key(FLEET, "ugv1", "map"), b"d1")
    fake.deliver(keys.agent_key(FLEET, "ugv2", "map"), b"d2")
    assert [e.payload for e in inbox.drain()] == [b"d1"]
    board.freeze()
    fake.deliver(keys.agent_key(FLEET, "ugv1", "map"), b"d3")
    fake.deliver(keys.agent_key(FLEET, "ugv2", "map"), b"d4")
    assert [e.payload for e in inbox.drain()] == [b"d4"]


def test_status_heartbeats_follow_the_link_state_and_are_never_lost_at_random() -> None:
    """With loss 0.9, an agent's status heartbeats all arrive on an up link, while its map
    deltas on the same link are lost."""
    port, fake, _ = _port("loss:0.9", "coord", {"coord": (0.0, 0.0), "ugv1": (1.0, 0.0)})
    inbox = Inbox()
    port.subscribe(keys.all_agents_key(FLEET, "status"), inbox, "status")
    port.subscribe(keys.all_agents_key(FLEET, "map"), inbox, "map")
    for i in range(50):
        fake.deliver(keys.agent_key(FLEET, "ugv1", "status"), b"s%d" % i)
        fake.deliver(keys.agent_key(FLEET, "ugv1", "map"), b"d%d" % i)
    tags = [e.tag for e in inbox.drain()]
    assert tags.count("status") == 50
    assert tags.count("map") < 25
