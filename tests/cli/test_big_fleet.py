"""A fleet of 100 UGVs as the user sees it: the table and the picture stay readable."""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from cli.sim import _print_table
from coordinator.services.exploration import AgentRecord, RunResult
from experiments import plots
from experiments.plots import explore as explore_plot
from protocol.grid import FREE, GridGeometry

_FLEET = 100


def _result() -> RunResult:
    """100 UGVs, inserted in text order (ugv1, ugv10, ugv100, ugv11, ...), each with a path."""
    geometry = GridGeometry(width=200, height=200, resolution_m=0.1)
    agents: dict[str, AgentRecord] = {}
    for name in sorted(f"ugv{i}" for i in range(1, _FLEET + 1)):
        i = int(name.removeprefix("ugv"))
        record = AgentRecord(agent_id=name, start_xy=(0.1 * i, 1.0))
        record.path.append(np.array([[0.1 * i, 1.0], [0.1 * i, 15.0]], dtype=np.float32))
        agents[name] = record
    return RunResult(
        completed=True,
        iterations=3,
        agents=agents,
        cells=np.full((200, 200), FREE, dtype=np.int8),
        geometry=geometry,
        iteration_times_s=[0.1, 0.1, 0.1],
        allocation_times_s=[0.01, 0.01, 0.01],
        rejected=Counter(),
        wall_time_s=1.0,
        frontier_cells=np.zeros((0, 2), dtype=np.int64),
    )


def _summary(result: RunResult) -> dict[str, Any]:
    return {
        "world": "w",
        "seed": 0,
        "completed": True,
        "iterations": result.iterations,
        "total_distance_m": 1400.0,
        "coverage": {"floor": 1.0},
        "iteration_time_s": {"median": 0.1, "p95": 0.1},
        "wall_time_s": 1.0,
        "agents": [
            {"id": r.agent_id, "kind": "ugv", "distance_m": 14.0} for r in result.agents.values()
        ],
    }


def test_the_table_lists_a_big_fleet_in_natural_order(capsys: pytest.CaptureFixture[str]) -> None:
    """The explore table lists ugv1, ugv2, ..., ugv10, ..., ugv100, not ugv1, ugv10, ugv100."""
    _print_table(_summary(_result()))
    out = capsys.readouterr().out
    rows = re.findall(r"^\W*(ugv\d+)\b", out, flags=re.MULTILINE)
    assert rows == [f"ugv{i}" for i in range(1, _FLEET + 1)]


def test_the_legend_of_a_big_fleet_names_the_first_robots_and_counts_the_rest(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """map.png of 100 UGVs names ugv1..ugv12 in the legend, "+88 more", and stays < 1200 px."""
    labels: list[str] = []
    save = plots.save_figure

    def keep_labels(fig: Any, path: Path, **kwargs: Any) -> Path:
        labels.extend(t.get_text() for ax in fig.axes for t in ax.get_legend().get_texts())
        return save(fig, path, **kwargs)

    monkeypatch.setattr(explore_plot, "save_figure", keep_labels)
    result = _result()
    path = explore_plot.draw_map(result, _summary(result), tmp_path / "map.png")
    robots = [label for label in labels if label.startswith("ugv")]
    assert robots == [f"ugv{i}" for i in range(1, 13)]
    assert "+88 more" in labels
    width, height = Image.open(path).size
    assert width < 1200 and height < 1200
