"""The recording package's exception hierarchy."""

from __future__ import annotations

__all__ = ["RecordingError", "RecordingFileError"]


class RecordingError(Exception):
    """Root of every error the recording package raises."""


class RecordingFileError(RecordingError):
    """An MCAP file cannot be read: missing, not MCAP, truncated, corrupt, or not tandem's."""
