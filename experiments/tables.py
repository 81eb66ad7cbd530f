"""Tables of experiment rows: dataclass rows to dicts, dicts to CSV."""

from __future__ import annotations

import csv
import dataclasses
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from experiments.errors import ExperimentError

__all__ = ["as_dicts", "write_rows"]


def as_dicts(rows: Iterable[Any]) -> list[dict[str, Any]]:
    """Dataclass rows as plain dicts (CSV column order = field order)."""
    out: list[dict[str, Any]] = []
    for row in rows:
        if not dataclasses.is_dataclass(row) or isinstance(row, type):
            raise ExperimentError(f"a table row must be a dataclass instance, got {row!r}")
        out.append(dataclasses.asdict(row))
    return out


def write_rows(path: Path, rows: Sequence[Mapping[str, object]]) -> None:
    """Write dict rows as CSV (header from the first row); creates the folder.

    Raises:
        ExperimentError: no rows, or rows whose keys differ from the first row's.
    """
    if not rows:
        raise ExperimentError(f"no rows to write to {path}")
    fields = list(rows[0])
    for i, row in enumerate(rows):
        if list(row) != fields:
            raise ExperimentError(f"row {i} has columns {list(row)}, the header is {fields}")
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
