"""The agent's path check against a brute-force oracle, and on a map read by windows."""

from __future__ import annotations

import itertools
import math

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gridmap.errors import PlanningError
from gridmap.paths import path_blocked, path_blocked_in
from protocol.grid import OCCUPIED, GridGeometry


def _sampled_cells(
    pts: list[tuple[float, float]], geo: GridGeometry
) -> set[tuple[int, int]] | None:
    """Every cell a polyline passes, sampled at half a cell, one point at a time."""
    res = geo.resolution_m
    samples = [pts[0]]
    for (ax, ay), (bx, by) in itertools.pairwise(pts):
        n = max(1, math.ceil(float(np.hypot(bx - ax, by - ay)) / (0.5 * res)))
        samples += [(ax + k / n * (bx - ax), ay + k / n * (by - ay)) for k in range(1, n + 1)]
    cells = {
        (math.floor((x - geo.origin_x_m) / res), math.floor((y - geo.origin_y_m) / res))
        for x, y in samples
    }
    inside = all(0 <= ix < geo.width and 0 <= iy < geo.height for ix, iy in cells)
    return cells if inside else None


def _oracle(
    cells: npt.NDArray[np.int8], geo: GridGeometry, pts: list[tuple[float, float]], radius: float
) -> bool:
    """The documented rule by brute force: every occupied cell against every path cell."""
    if len(pts) < 2:
        return False
    first, rest = _sampled_cells(pts[:2], geo), _sampled_cells(pts[1:], geo)
    if first is None or rest is None:
        return True
    occupied = {(int(ix), int(iy)) for iy, ix in np.argwhere(cells == OCCUPIED)}
    if first & occupied:
        return True
    reach = math.floor(radius / geo.resolution_m)
    return any(
        abs(ox - px) <= reach
        and abs(oy - py) <= reach
        and ((ox - px) ** 2 + (oy - py) ** 2) * geo.resolution_m**2 <= radius**2
        for px, py in rest
        for ox, oy in occupied
    )


@st.composite
def _cases(
    draw: st.DrawFn,
) -> tuple[npt.NDArray[np.int8], GridGeometry, list[tuple[float, float]], float]:
    width, height = draw(st.integers(1, 24)), draw(st.integers(1, 24))
    res = draw(st.sampled_from([0.03, 0.05, 0.1, 0.3, 0.5]))
    geo = GridGeometry(
        width=width,
        height=height,
        resolution_m=res,
        origin_x_m=draw(st.sampled_from([0.0, -1.3, 2.7])),
        origin_y_m=draw(st.sampled_from([0.0, 0.9, -0.4])),
    )
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    density = draw(st.sampled_from([0.0, 0.01, 0.05, 0.2]))
    cells = rng.choice(np.array([-1, 0], dtype=np.int8), size=(height, width))
    cells[rng.random((height, width)) < density] = OCCUPIED
    # Radii on and next to whole multiples of the cell: where the disc's float rule bites.
    k = draw(st.integers(0, 8))
    radius = draw(
        st.sampled_from([k * res, k * res * (1 + 1e-12), k * res * (1 - 1e-12), k * res / 3])
    )
    n = draw(st.integers(1, 5))
    # Points inside the grid, or (sometimes) up to 2 or 40 cells beyond its edges.
    margin = draw(st.sampled_from([0, 0, 0, 2, 40])) * res
    span_x, span_y = width * res + 2 * margin, height * res + 2 * margin
    pts = [
        (
            geo.origin_x_m - margin + float(rng.random()) * span_x,
            geo.origin_y_m - margin + float(rng.random()) * span_y,
        )
        for _ in range(n)
    ]
    if n and draw(st.booleans()):  # snap to cell centres, as a planner's polyline is
        snapped = [geo.world_to_cell(x, y) for x, y in pts]
        pts = [
            geo.cell_to_world(*c) if geo.contains(*c) else p
            for c, p in zip(snapped, pts, strict=True)
        ]
    return cells, geo, pts, radius


@settings(max_examples=400, deadline=None)
@given(_cases())
def test_the_check_matches_the_brute_force_rule(
    case: tuple[npt.NDArray[np.int8], GridGeometry, list[tuple[float, float]], float],
) -> None:
    """path_blocked says blocked exactly when the rule, checked cell by cell, says so."""
    cells, geo, pts, radius = case
    assert path_blocked(cells, geo, pts, radius) == _oracle(cells, geo, pts, radius)


@settings(max_examples=100, deadline=None)
@given(_cases())
def test_a_windowed_map_gives_the_answer_of_the_whole_map(
    case: tuple[npt.NDArray[np.int8], GridGeometry, list[tuple[float, float]], float],
) -> None:
    """Checking on a map joined only on the windows asked for equals checking the joined map."""
    cells, geo, pts, radius = case
    rng = np.random.default_rng(len(pts))
    values = np.array([-1, 0, OCCUPIED], dtype=np.int8)
    other: npt.NDArray[np.int8] = values[rng.choice(3, size=cells.shape, p=[0.5, 0.45, 0.05])]

    def window(rows: slice, cols: slice) -> npt.NDArray[np.int8]:
        return np.maximum(cells[rows, cols], other[rows, cols])

    whole = path_blocked(np.maximum(cells, other), geo, pts, radius)
    assert path_blocked_in(window, geo, pts, radius) == whole


def test_a_window_of_the_wrong_shape_is_refused() -> None:
    """A window reader that returns another box than asked for is a PlanningError."""
    geo = GridGeometry(width=6, height=5, resolution_m=0.5)
    cells = np.zeros((5, 6), dtype=np.int8)
    with pytest.raises(PlanningError, match="window"):
        path_blocked_in(lambda rows, cols: cells, geo, [(0.3, 0.3), (1.8, 0.3)], 0.5)
