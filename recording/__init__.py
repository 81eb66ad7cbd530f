"""Bus recording to MCAP, the Foxglove live view, and replay (DESIGN.md "Outputs").

A layer beside the coordinator: it imports protocol and gridmap only. Raw bus messages
are recorded with their key as topic (encoding ``msgpack``); derived channels use
Foxglove's well-known schemas (:mod:`recording.topics` names them).
"""

from recording.colors import agent_color, agent_color_hex
from recording.errors import RecordingError, RecordingFileError
from recording.reader import BusMessage, ChannelInfo, Recording, read_recording
from recording.recorder import (
    ANY_FLEET,
    DEFAULT_LIVE_PORT,
    BusRecorder,
    Recorder,
    fleet_pattern,
    run_recorder,
)
from recording.replay import ReplayResult, check_speed, replay, retarget
from recording.stand_in import StandIns, recorded_agents
from recording.summary import final_maps, recording_summary
from recording.view import FleetView

__all__ = [
    "ANY_FLEET",
    "DEFAULT_LIVE_PORT",
    "BusMessage",
    "BusRecorder",
    "ChannelInfo",
    "FleetView",
    "Recorder",
    "Recording",
    "RecordingError",
    "RecordingFileError",
    "ReplayResult",
    "StandIns",
    "agent_color",
    "agent_color_hex",
    "check_speed",
    "final_maps",
    "fleet_pattern",
    "read_recording",
    "recorded_agents",
    "recording_summary",
    "replay",
    "retarget",
    "run_recorder",
]
