"""Shared builders for the watchman tests: small random GTSP instances."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from coordinator.watchman import DepotCosts, GtspInstance, Pairing

Builder = Callable[..., GtspInstance]


def partition_instance(seed: int, n: int, k: int) -> GtspInstance:
    """Random Euclidean points split into ``k`` disjoint non-empty clusters."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 10, (n, 2))
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    labels = np.concatenate([np.arange(k), rng.integers(0, k, n - k)])
    rng.shuffle(labels)
    clusters = tuple(tuple(np.flatnonzero(labels == c).tolist()) for c in range(k))
    return GtspInstance(distance=d, clusters=clusters, exactly_one=True)


def random_instance(
    seed: int,
    *,
    n: int = 5,
    k: int = 3,
    m: int = 1,
    layout: str = "free",
    integer: bool = False,
) -> GtspInstance:
    """A random metric GTSP: points in a square, clusters of 1-2 vertices.

    ``layout``: ``free`` (distinct starts and finishes, free pairing), ``own`` (robot r
    returns to start r, fixed pairing), ``same`` (one depot), ``same-finish`` (distinct
    starts, one finish), ``closed`` (no depots).
    """
    rng = np.random.default_rng(seed)
    pts = rng.integers(0, 10, (n + 2 * m, 2)).astype(float)
    if integer:
        d = np.abs(pts[:, None] - pts[None]).sum(axis=2)  # Manhattan: integer and metric
    else:
        pts += rng.uniform(0, 1, pts.shape)
        d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    clusters = tuple(
        tuple(sorted(rng.choice(n, int(rng.integers(1, 3)), replace=False).tolist()))
        for _ in range(k)
    )
    v = np.arange(n)
    if layout == "closed":
        return GtspInstance(distance=d[:n, :n].copy(), clusters=clusters)
    starts = np.arange(n, n + m)
    finishes = {
        "free": np.arange(n + m, n + 2 * m),
        "own": starts,
        "same": np.full(m, n),
        "same-finish": np.full(m, n + m),
    }[layout]
    if layout == "same":
        starts = np.full(m, n)
    return GtspInstance(
        distance=d[:n, :n].copy(),
        clusters=clusters,
        depots=DepotCosts(
            start=d[np.ix_(starts, v)].copy(),
            finish=d[np.ix_(v, finishes)].copy(),
            direct=d[np.ix_(starts, finishes)].copy(),
        ),
        pairing=Pairing.FIXED if layout == "own" else Pairing.FREE,
    )


@pytest.fixture
def make_instance() -> Builder:
    """The random instance builder."""
    return random_instance
