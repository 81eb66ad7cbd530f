"""The inbox bounds what one sender can queue, and leaves the other senders alone."""

from __future__ import annotations

import pytest

from protocol.port import Envelope, Inbox


def _env(key: str, size: int = 10) -> Envelope:
    return Envelope("map", "sample", key, b"x" * size)


def test_a_flooding_sender_is_capped_by_count() -> None:
    """Past max_per_key waiting envelopes of one key, more are dropped and counted."""
    inbox = Inbox(max_per_key=5)
    for _ in range(50):
        inbox.push(_env("tandem/f/agent/a/map"))
    inbox.push(_env("tandem/f/agent/b/map"))
    keys = [e.key for e in inbox.drain()]
    assert keys.count("tandem/f/agent/a/map") == 5
    assert keys.count("tandem/f/agent/b/map") == 1
    assert inbox.dropped == {"tandem/f/agent/a/map": 45}


def test_a_flooding_sender_is_capped_by_bytes_but_one_big_envelope_passes() -> None:
    """The byte budget per key holds, but a single envelope larger than it is admitted."""
    inbox = Inbox(max_bytes_per_key=100)
    inbox.push(_env("k", 500))
    inbox.push(_env("k", 10))
    assert [len(e.payload) for e in inbox.drain()] == [500]
    for _ in range(20):
        inbox.push(_env("k", 30))
    assert len(inbox.drain()) == 3
    assert inbox.dropped["k"] == 1 + 17


def test_draining_frees_the_senders_share() -> None:
    """Once the owner took a sender's envelopes, that sender may queue again."""
    inbox = Inbox(max_per_key=2)
    for _ in range(3):
        inbox.push(_env("k"))
    assert inbox.get(0) is not None and inbox.get(0) is not None and inbox.get(0) is None
    inbox.push(_env("k"))
    inbox.push(_env("k"))
    assert len(inbox.drain()) == 2 and inbox.dropped["k"] == 1


def test_an_inbox_needs_room() -> None:
    """A zero cap is a configuration error, not a silent black hole."""
    with pytest.raises(ValueError, match="room"):
        Inbox(max_per_key=0)


def test_the_owner_loop_counts_inbox_drops_as_rejections() -> None:
    """Envelopes dropped by the inbox show in the loop's rejections as InboxOverflow."""
    from protocol.loop import OwnerLoop
    from tests.protocol.fake_port import FakePort

    loop = OwnerLoop(FakePort(), name="test")
    loop.inbox = Inbox(max_per_key=1)
    seen: list[bytes] = []
    loop.subscribe("k", lambda key, payload: seen.append(payload))
    for _ in range(4):
        loop.inbox.push(Envelope("k", "sample", "k", b"x"))
    loop.drain()
    assert loop.rejected["InboxOverflow"] == 3
