"""What the sweep commands' tests check alike: a bad flag is a user error that writes nothing."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from cli.sim import main

#: The first bytes of every PNG file.
PNG = b"\x89PNG\r\n\x1a\n"


def read_csv(path: Path) -> list[dict[str, str]]:
    """The rows of a CSV file as dicts of strings."""
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def assert_user_error(
    argv: list[str], out: Path, prog: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """``argv`` exits 2 with ``prog``'s error line saying ``message``, no traceback, and
    nothing written under ``out``."""
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(prog)
    assert message in err
    assert "Traceback" not in err
    assert not out.exists()
