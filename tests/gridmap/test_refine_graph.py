"""The corridor's fine graph, built row by row: the graph of its edge list, entry for entry."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_array

from gridmap.refine import _fine_graph

RES = 0.05


def _edge_list_graph(
    passable: npt.NDArray[np.bool_], flat: npt.NDArray[np.int64], res: float = RES
) -> coo_array:
    """The oracle: every allowed move of the cells ``flat`` as (source, target) pairs."""
    height, width = passable.shape
    at = {int(c): i for i, c in enumerate(flat)}
    rows, cols, data = [], [], []
    for i, c in enumerate(flat.tolist()):
        y, x = divmod(c, width)
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                jx, jy = x + dx, y + dy
                if (dx, dy) == (0, 0) or not (0 <= jx < width and 0 <= jy < height):
                    continue
                j = at.get(jy * width + jx)
                if j is None or (dx and dy and not (passable[y, jx] and passable[jy, x])):
                    continue
                rows.append(i)
                cols.append(j)
                data.append(res * math.sqrt(2.0) if dx and dy else res)
    return coo_array((data, (rows, cols)), shape=(flat.size, flat.size))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10**6), share=st.floats(0.1, 1.0))
def test_fine_graph_equals_edge_list_graph(seed: int, share: float) -> None:
    """Same indptr, indices and weights as the CSR of the moves' edge list."""
    rng = np.random.default_rng(seed)
    passable = rng.random((17, 23)) < 0.8
    cells = np.flatnonzero(passable.reshape(-1))
    flat = np.sort(cells[rng.random(cells.size) < share])
    graph = _fine_graph(passable, flat, RES)
    expected = _edge_list_graph(passable, flat).tocsr()
    expected.sort_indices()
    assert np.array_equal(graph.indptr, expected.indptr)
    assert np.array_equal(graph.indices, expected.indices)
    assert graph.data.tobytes() == expected.data.tobytes()
