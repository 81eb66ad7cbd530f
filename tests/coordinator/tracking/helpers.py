"""Shared test helpers: the benchmark data folder and small random instances."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coordinator.tracking.generator import random_instance
from coordinator.tracking.model import TrackingProblem
from experiments.data import SATA_DATA


def sata_dir() -> Path:
    """The authors' benchmark folder, shipped with the package (experiments/data/sata)."""
    return SATA_DATA


def instance_path(targets: str, degree: str, robots: str, k: str) -> Path:
    """Path of output_k.txt for one row of t50_results.csv."""
    return sata_dir() / "t50" / f"t50d{degree}" / f"{robots}_{targets}_{degree}" / f"output_{k}.txt"


def small(seed: int, *, weighted: bool = False, ppr: int = 2) -> TrackingProblem:
    """A small seeded instance that brute force can enumerate."""
    rng = np.random.default_rng(seed)
    robots = int(rng.integers(2, 7))
    targets = int(rng.integers(2, 9))
    degree = float(rng.uniform(1.0, min(3.0, robots * ppr)))
    return random_instance(
        rng,
        robots=robots,
        targets=targets,
        degree=degree,
        primitives_per_robot=ppr,
        weighted=weighted,
    )
