"""Saving and loading a :class:`~coordinator.services.exploration.RunResult` (one ``.npz`` file).

Scalars and short lists travel as JSON in ``meta``; arrays as npz members: each agent's
path, the final cells, the frontier cells, and the per-iteration newly FREE cells as one
concatenated ``newly_free`` array split by ``newly_free_counts``. A file written before the
time series existed loads with empty ones.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from coordinator.errors import CoordinatorError
from coordinator.services.exploration import AgentRecord, RunResult
from protocol.grid import GridGeometry


class ResultFileError(CoordinatorError):
    """A result file is missing, truncated or not a tandem result."""


def save_result(result: RunResult, path: str | Path) -> None:
    """Write ``result`` to ``path`` (numpy ``.npz``)."""
    meta: dict[str, Any] = {
        "completed": result.completed,
        "iterations": result.iterations,
        "geometry": {
            "width": result.geometry.width,
            "height": result.geometry.height,
            "resolution_m": result.geometry.resolution_m,
            "origin_x_m": result.geometry.origin_x_m,
            "origin_y_m": result.geometry.origin_y_m,
            "frame": result.geometry.frame,
        },
        "iteration_times_s": result.iteration_times_s,
        "allocation_times_s": result.allocation_times_s,
        "rejected": dict(result.rejected),
        "wall_time_s": result.wall_time_s,
        "mission_times_s": result.mission_times_s,
        "first_iteration": result.first_iteration,
        "planning_cell_m": result.planning_cell_m,
        "build_times_s": result.build_times_s,
        "goals_left": result.goals_left,
        "stopped": result.stopped,
        "solve_times_s": result.solve_times_s,
        "teams": result.teams,
        "team_of": result.team_of,
        "agents": [
            {
                "agent_id": r.agent_id,
                "kind": r.kind,
                "distance_m": r.distance_m,
                "start_xy": r.start_xy,
                "drops": r.drops,
            }
            for r in result.agents.values()
        ],
    }
    arrays: dict[str, Any] = {
        f"path_{r.agent_id}": (
            np.concatenate(r.path) if r.path else np.zeros((0, 2), dtype=np.float32)
        )
        for r in result.agents.values()
    }
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    arrays["cells"] = result.cells
    arrays["frontier_cells"] = result.frontier_cells
    if result.elevated_cells is not None:
        arrays["elevated_cells"] = result.elevated_cells
    arrays["newly_free"] = (
        np.concatenate(result.newly_free).astype(np.uint32)
        if result.newly_free
        else np.zeros(0, dtype=np.uint32)
    )
    arrays["newly_free_counts"] = np.array([a.size for a in result.newly_free], dtype=np.int64)
    np.savez_compressed(Path(path), allow_pickle=False, **arrays)


def load_result(path: str | Path) -> RunResult:
    """Read a result written by :func:`save_result`."""
    try:
        with np.load(Path(path)) as data:
            meta = json.loads(bytes(data["meta"]).decode())
            geometry = GridGeometry(**meta["geometry"])
            agents: dict[str, AgentRecord] = {}
            for item in meta["agents"]:
                start = item["start_xy"]
                record = AgentRecord(
                    agent_id=item["agent_id"],
                    kind=item["kind"],
                    distance_m=float(item["distance_m"]),
                    start_xy=None if start is None else (float(start[0]), float(start[1])),
                    drops=int(item["drops"]),
                )
                record.path = [np.asarray(data[f"path_{record.agent_id}"], dtype=np.float32)]
                agents[record.agent_id] = record
            if "newly_free_counts" in data:
                counts = np.asarray(data["newly_free_counts"], dtype=np.int64)
                flat = np.asarray(data["newly_free"], dtype=np.uint32)
                if int(counts.sum()) != flat.size or bool((counts < 0).any()):
                    raise ValueError("newly_free does not add up to its counts")
                newly_free = np.split(flat, np.cumsum(counts)[:-1]) if counts.size else []
            else:
                newly_free = []
            return RunResult(
                completed=bool(meta["completed"]),
                iterations=int(meta["iterations"]),
                agents=agents,
                cells=np.asarray(data["cells"], dtype=np.int8),
                geometry=geometry,
                iteration_times_s=[float(v) for v in meta["iteration_times_s"]],
                allocation_times_s=[float(v) for v in meta["allocation_times_s"]],
                rejected=Counter({str(k): int(v) for k, v in meta["rejected"].items()}),
                wall_time_s=float(meta["wall_time_s"]),
                frontier_cells=np.asarray(data["frontier_cells"], dtype=np.int64),
                mission_times_s=[float(v) for v in meta.get("mission_times_s", [])],
                newly_free=newly_free,
                first_iteration=int(meta.get("first_iteration", 0)),
                planning_cell_m=float(meta.get("planning_cell_m", 0.0)),
                elevated_cells=(
                    np.asarray(data["elevated_cells"], dtype=np.int8)
                    if "elevated_cells" in data
                    else None
                ),
                build_times_s=[float(v) for v in meta.get("build_times_s", [])],
                goals_left=int(meta.get("goals_left", 0)),
                stopped=_stop_word(meta.get("stopped")),
                solve_times_s=[float(v) for v in meta.get("solve_times_s", [])],
                teams=[dict(t) for t in meta.get("teams", [])],
                team_of={str(a): int(t) for a, t in meta.get("team_of", {}).items()},
            )
    except (OSError, KeyError, ValueError, TypeError, EOFError) as exc:
        raise ResultFileError(f"{path} is not a readable tandem run result: {exc}") from exc


def _stop_word(value: object) -> str | None:
    """``RunResult.stopped`` as stored: a word or null (absent in older files)."""
    if value is None or isinstance(value, str):
        return value
    raise TypeError(f"stopped must be a word or null, got {value!r}")
