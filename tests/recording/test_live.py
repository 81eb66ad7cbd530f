"""The live view: a WebSocket client on localhost receives the grid and the poses."""

from __future__ import annotations

import json
import struct
import time
from typing import Any

from protocol import codec
from protocol.keys import COORD_ID
from protocol.messages import Pose
from recording import Recorder
from tests.recording.helpers import delta
from tests.recording.wsclient import WsClient


def _advertised(client: WsClient, topics: set[str], deadline_s: float) -> dict[str, int]:
    """Channel ids of ``topics`` from the server's advertise messages."""
    ids: dict[str, int] = {}
    end = time.monotonic() + deadline_s
    while not topics <= set(ids) and time.monotonic() < end:
        opcode, payload = client.recv()
        if opcode == 1:
            message: dict[str, Any] = json.loads(payload)
            if message.get("op") == "advertise":
                ids.update({c["topic"]: c["id"] for c in message["channels"]})
    return ids


def test_a_local_websocket_client_receives_the_grid_and_poses() -> None:
    """Subscribed to /map/floor and /agents/ugv1/pose, a client gets both, raw keys hidden."""
    with Recorder(None, live=True, port=0) as recorder:
        port = recorder.live_port
        assert port is not None
        recorder.take("tandem/f/agent/ugv1/map", codec.encode(delta("ugv1", 0, {3: 0})))
        recorder.take(
            "tandem/f/agent/ugv1/pose", codec.encode(Pose(agent_id="ugv1", stamp_s=0, x_m=1, y_m=2))
        )
        client = WsClient(port)
        try:
            ids = _advertised(client, {"/map/floor", "/agents/ugv1/pose"}, 10)
            assert {"/map/floor", "/agents/ugv1/pose"} <= set(ids)
            assert not any(topic.startswith("tandem/") for topic in ids)
            client.send_json(
                {
                    "op": "subscribe",
                    "subscriptions": [
                        {"id": 1, "channelId": ids["/map/floor"]},
                        {"id": 2, "channelId": ids["/agents/ugv1/pose"]},
                    ],
                }
            )
            got: set[int] = set()
            end = time.monotonic() + 10
            while got != {1, 2} and time.monotonic() < end:
                # The server streams live only: publish until both subscriptions have data.
                coord = delta(COORD_ID, len(got), {4 + len(got): 100})
                recorder.take("tandem/f/coord/map", codec.encode(coord))
                pose = Pose(agent_id="ugv1", stamp_s=1, x_m=1.5, y_m=2)
                recorder.take("tandem/f/agent/ugv1/pose", codec.encode(pose))
                client.sock.settimeout(0.5)
                try:
                    while True:
                        opcode, payload = client.recv()
                        if opcode == 2 and payload[0] == 0x01:  # binary MessageData
                            (subscription,) = struct.unpack_from("<I", payload, 1)
                            got.add(subscription)
                except TimeoutError:
                    pass
            assert got == {1, 2}
        finally:
            client.close()
