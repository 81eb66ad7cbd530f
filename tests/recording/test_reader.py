"""A truncated, corrupt or foreign file is refused as a whole with a clear error."""

from __future__ import annotations

from pathlib import Path

import pytest

from recording import RecordingFileError, read_recording
from tests.recording.helpers import record, short_run


@pytest.fixture
def good(tmp_path: Path) -> bytes:
    """The bytes of a valid recording."""
    record(tmp_path / "good.mcap", short_run())
    return (tmp_path / "good.mcap").read_bytes()


@pytest.mark.parametrize("keep", [0.3, 0.6, 0.9, 0.99])
def test_a_truncated_file_is_refused(tmp_path: Path, good: bytes, keep: float) -> None:
    """A file cut anywhere is refused, naming the file."""
    path = tmp_path / "cut.mcap"
    path.write_bytes(good[: int(len(good) * keep)])
    with pytest.raises(RecordingFileError, match=r"cut\.mcap"):
        read_recording(path)


def test_a_flipped_byte_fails_a_crc(tmp_path: Path, good: bytes) -> None:
    """One changed byte inside the data is caught by the CRCs."""
    data = bytearray(good)
    data[len(data) // 3] ^= 0xFF
    path = tmp_path / "flip.mcap"
    path.write_bytes(bytes(data))
    with pytest.raises(RecordingFileError, match=r"flip\.mcap"):
        read_recording(path)


def test_a_file_that_is_not_mcap_is_refused(tmp_path: Path) -> None:
    """A text file is not a recording."""
    path = tmp_path / "notes.mcap"
    path.write_text("not a recording\n")
    with pytest.raises(RecordingFileError, match="not a valid MCAP"):
        read_recording(path)


def test_a_missing_file_is_refused(tmp_path: Path) -> None:
    """No such file: said so."""
    with pytest.raises(RecordingFileError, match="no such file"):
        read_recording(tmp_path / "absent.mcap")


def test_the_good_file_reads(tmp_path: Path, good: bytes) -> None:
    """The untouched bytes read back (the failures above are the damage's, not the reader's)."""
    path = tmp_path / "copy.mcap"
    path.write_bytes(good)
    assert len(read_recording(path).messages) == len(short_run())
