"""What a plain ``pip install .`` carries: the data the experiment commands read by default."""

from __future__ import annotations

import tomllib
from pathlib import Path

from cli.experiment_tracking import DEFAULT_DATA

REPO = Path(__file__).resolve().parents[2]


def test_the_tracking_data_ships_with_the_package() -> None:
    """Every file of experiment tracking's default data folder is in the package data."""
    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    package = REPO / "experiments"
    globs = project["tool"]["setuptools"]["package-data"]["experiments"]
    shipped = {p for pattern in globs for p in package.glob(pattern) if p.is_file()}
    data = {p for p in DEFAULT_DATA.rglob("*") if p.is_file()}
    assert DEFAULT_DATA.is_relative_to(package) and data
    assert sorted(str(p.relative_to(package)) for p in data - shipped) == []
