"""Reading a tandem recording back: the whole file is checked before anything is used.

:func:`read_recording` walks every record of an MCAP file with CRC checks (chunks, data
section, summary) and requires the footer, so a truncated or corrupt file is refused as a
whole with a :class:`~recording.errors.RecordingFileError` naming what is wrong, before a
replay publishes a single message.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from mcap.exceptions import McapError
from mcap.records import Channel, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from recording import topics
from recording.errors import RecordingFileError

__all__ = ["BusMessage", "ChannelInfo", "Recording", "read_recording"]

#: Largest single record read (a map delta is at most ~80 MB, a grid 2 bytes a cell).
MAX_RECORD_BYTES: Final = 1 << 30


@dataclass(frozen=True, slots=True, kw_only=True)
class BusMessage:
    """One recorded bus message: the key it came on, its payload and receive time."""

    key: str
    payload: bytes
    log_time_ns: int


@dataclass(frozen=True, slots=True, kw_only=True)
class ChannelInfo:
    """One channel of the file: topic, encodings, schema name and message count."""

    topic: str
    message_encoding: str
    schema_name: str
    metadata: dict[str, str]
    count: int


@dataclass(frozen=True, slots=True, kw_only=True)
class Recording:
    """A checked recording: its raw bus messages in log-time order, and every channel."""

    path: Path
    messages: tuple[BusMessage, ...]
    channels: tuple[ChannelInfo, ...]
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)

    def counts(self) -> dict[str, int]:
        """Messages per topic, every channel included."""
        return {c.topic: c.count for c in self.channels}

    @property
    def duration_s(self) -> float:
        """Receive time from the first raw message to the last."""
        if not self.messages:
            return 0.0
        return (self.messages[-1].log_time_ns - self.messages[0].log_time_ns) / 1e9


def read_recording(path: str | Path) -> Recording:
    """Read and check an MCAP recording.

    Raises:
        RecordingFileError: the file is missing or unreadable, is not MCAP, is truncated
            (no footer), fails a CRC, or holds messages on channels it never declared.
    """
    p = Path(path)
    if not p.is_file():
        raise RecordingFileError(f"{p}: no such file")
    try:
        with p.open("rb") as stream:
            return _read(
                p, StreamReader(stream, validate_crcs=True, record_size_limit=MAX_RECORD_BYTES)
            )
    except RecordingFileError:
        raise
    except OSError as exc:
        raise RecordingFileError(f"{p}: cannot read: {exc.strerror or exc}") from exc
    except McapError as exc:
        raise RecordingFileError(
            f"{p}: not a valid MCAP file ({type(exc).__name__}: {exc})"
        ) from exc
    except (ValueError, EOFError, KeyError, IndexError) as exc:  # malformed records
        raise RecordingFileError(f"{p}: corrupt MCAP file ({type(exc).__name__}: {exc})") from exc
    except Exception as exc:  # zstd/lz4 decompressors raise their own error types
        raise RecordingFileError(f"{p}: corrupt MCAP file ({type(exc).__name__}: {exc})") from exc


def _read(path: Path, reader: StreamReader) -> Recording:
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    counts: Counter[int] = Counter()
    raw: list[BusMessage] = []
    metadata: dict[str, dict[str, str]] = {}
    ended = False
    data_end = False
    for record in reader.records:
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels.setdefault(record.id, record)
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                raise RecordingFileError(
                    f"{path}: a message on channel {record.channel_id}, which was never declared"
                )
            counts[record.channel_id] += 1
            if channel.metadata.get(topics.BUS_METADATA) == "bus":
                raw.append(
                    BusMessage(key=channel.topic, payload=record.data, log_time_ns=record.log_time)
                )
        elif isinstance(record, Metadata):
            metadata[record.name] = dict(record.metadata)
        elif isinstance(record, DataEnd):
            data_end = True
        elif isinstance(record, Footer):
            ended = True
    if not ended or not data_end:
        raise RecordingFileError(f"{path}: truncated MCAP file (it ends before its footer)")
    raw.sort(key=lambda m: m.log_time_ns)  # stable: equal times keep the file's order
    infos = tuple(
        ChannelInfo(
            topic=c.topic,
            message_encoding=c.message_encoding,
            schema_name=schemas[c.schema_id].name if c.schema_id in schemas else "",
            metadata=dict(c.metadata),
            count=counts[c.id],
        )
        for c in sorted(channels.values(), key=lambda c: c.id)
    )
    return Recording(path=path, messages=tuple(raw), channels=infos, metadata=metadata)
