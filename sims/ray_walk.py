"""The compiled grid walk behind the simulated laser: every ray's cells, crossing by crossing.

Each ray walks the cells it crosses in order (Amanatides & Woo, "A Fast Voxel Traversal
Algorithm for Ray Tracing", Eurographics 1987, §3): along a ray the crossings of vertical
grid lines happen at ``t = tMaxX + k·tDeltaX`` and those of horizontal lines at
``t = tMaxY + m·tDeltaY`` (cells along the ray). The cell entered at a vertical crossing
has column ``ix0 + stepX·(k+1)`` and row ``iy0 + stepY·n``, where ``n`` counts the
horizontal crossings at or before it, ``floor((t - tMaxY) / tDeltaY) + 1``; at a horizontal
crossing, symmetrically, the row steps ``m + 1`` times and the column counts the vertical
crossings before it, ``ceil((t - tMaxX) / tDeltaX)``; both counts are clipped to
``[0, ceil(range) + 1]``. Every cell comes from these formulas, not from a stepped index, so
the walk sees exactly the cells of the vectorised walk of every crossing that the
simulations were recorded with, bit for bit: a ray passes free cells in order of ``t`` (the
horizontal crossing first at a tie) and stops at its range or at the first cell that is not
free (an occupied one is seen, an unknown one or one off the grid is not). The kernel takes
each axis's crossings alone, which is the same walk: the vertical lines up to their first
block, then the horizontal lines up to that distance or their own first block; whichever
comes first ends the ray.

The walk is one numba kernel (compiled on the first call and cached on disk, no fastmath, so
every float operation is the IEEE one numpy does) that releases the GIL: the agents of a
fleet scan on threads of one process.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

from protocol.grid import FREE, OCCUPIED, UNKNOWN

__all__ = ["walk_rays", "window_shape"]

# Direction components below this are treated as parallel to the grid lines.
_MIN_COMPONENT = 1e-12
# Marks of the window (one byte a cell): a cell not seen, seen free, seen occupied.
_NONE, _SEEN_FREE, _SEEN_OCCUPIED = 0, 1, 2


def window_shape(range_cells: float) -> tuple[int, int]:
    """Rows and 8-byte words of the window of marks: a square around the sensor cell, wide
    enough to hold every cell seen (the crossing counts are clipped to ceil(range) + 1)."""
    side = 2 * (math.ceil(range_cells) + 2) + 1
    return side, (side + 7) // 8


def walk_rays(
    *,
    cells: npt.NDArray[np.int8],
    gx: float,
    gy: float,
    cos: npt.NDArray[np.float64],
    sin: npt.NDArray[np.float64],
    range_cells: float,
    window: npt.NDArray[np.uint64],
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int8]]:
    """The cells seen by rays from grid point (gx, gy) in the directions (cos, sin).

    ``cells`` is the C-contiguous truth grid (rows are y); the sensor's cell must be on it
    and free. ``window`` is an all-zero C-contiguous array of :func:`window_shape`, which the
    walk marks and leaves all zero again (one per thread).

    Returns:
        Flat indices of the cells seen (int64, strictly increasing) and their values (int8).
    """
    seen: npt.NDArray[np.int64]
    values: npt.NDArray[np.int8]
    seen, values = _walk(
        cells, float(gx), float(gy), cos, sin, float(range_cells),
        math.ceil(range_cells) + 1, window,
    )  # fmt: skip
    return seen, values


@numba.njit(cache=True, nogil=True)
def _walk(  # noqa: PLR0917  # numba kernels take no keyword-only arguments
    cells: npt.NDArray[np.int8],
    gx: float,
    gy: float,
    cos: npt.NDArray[np.float64],
    sin: npt.NDArray[np.float64],
    range_cells: float,
    n_k: int,
    words: npt.NDArray[np.uint64],
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int8]]:
    """The kernel of :func:`walk_rays`; ``n_k`` is the clip of the crossing counts."""
    height, width = cells.shape
    fx, fy = math.floor(gx), math.floor(gy)
    ix0, iy0 = int(fx), int(fy)
    marks = words.view(np.int8)  # a word's marks are its eight bytes
    stride = marks.shape[1]  # of a row of marks
    flat_marks = marks.reshape(marks.size)  # a view: the marks are C-contiguous
    reach = (words.shape[0] - 1) // 2
    marks[reach, reach] = _SEEN_FREE
    count = 1
    # Window rows and columns that bound every mark: along a ray both coordinates move
    # one way, so its last cells, with the sensor's, bound the cells it saw.
    row_min = row_max = col_min = col_max = reach
    # The window cells and distances of a ray's free vertical-line crossings.
    x_cells = np.empty(n_k + 1, dtype=np.int64)
    x_t = np.empty(n_k + 1, dtype=np.float64)
    for ray in range(len(cos)):
        dx, dy = cos[ray], sin[ray]
        step_x = -1 if dx < 0 else 1
        step_y = -1 if dy < 0 else 1
        mag_x = max(abs(dx), _MIN_COMPONENT)
        mag_y = max(abs(dy), _MIN_COMPONENT)
        t0_x = ((gx - fx) if dx < 0 else (fx + 1.0 - gx)) / mag_x
        t0_y = ((gy - fy) if dy < 0 else (fy + 1.0 - gy)) / mag_y
        dt_x = 1.0 / mag_x
        dt_y = 1.0 / mag_y

        # Each axis's crossings alone, in order (no branch on which axis comes next, which
        # follows no pattern a branch predictor learns). First the vertical lines up to
        # their first block (first_x) or the range; the cells before it are kept.
        first_x = math.inf
        hit_x = -1
        n_x = 0
        for k in range(n_k):
            t = t0_x + float(k) * dt_x
            if t > range_cells:
                break
            off_x = step_x * (k + 1)
            off_y = step_y * min(max(math.floor((t - t0_y) / dt_y) + 1, 0), n_k)
            ix, iy = ix0 + off_x, iy0 + off_y
            value = cells[iy, ix] if 0 <= ix < width and 0 <= iy < height else UNKNOWN
            at = (reach + off_y) * stride + reach + off_x
            if value != FREE:
                first_x = t
                hit_x = at if value == OCCUPIED else -1
                break
            x_cells[n_x] = at
            x_t[n_x] = t
            n_x += 1

        # Then the horizontal lines up to first_x (a tie goes to the horizontal line): each
        # is seen unless it blocks, which makes its distance the ray's end.
        limit = min(range_cells, first_x)
        t_block = first_x
        hit = hit_x
        last = reach * stride + reach
        for k in range(n_k):
            t = t0_y + float(k) * dt_y
            if t > limit:
                break
            off_y = step_y * (k + 1)
            off_x = step_x * min(max(math.ceil((t - t0_x) / dt_x), 0), n_k)
            ix, iy = ix0 + off_x, iy0 + off_y
            value = cells[iy, ix] if 0 <= ix < width and 0 <= iy < height else UNKNOWN
            at = (reach + off_y) * stride + reach + off_x
            if value != FREE:
                t_block = t
                hit = at if value == OCCUPIED else -1
                break
            count += flat_marks[at] == _NONE
            flat_marks[at] = _SEEN_FREE
            last = at
        # The vertical-line cells before the block are seen; the stopping cell if occupied
        # (never also seen free: no ray passes it).
        n_seen = n_x
        while n_seen > 0 and x_t[n_seen - 1] >= t_block:
            n_seen -= 1
        for i in range(n_seen):
            at = x_cells[i]
            count += flat_marks[at] == _NONE
            flat_marks[at] = _SEEN_FREE
        if hit >= 0:
            count += flat_marks[hit] == _NONE
            flat_marks[hit] = _SEEN_OCCUPIED
        for at in (last, x_cells[n_seen - 1] if n_seen > 0 else last, hit if hit >= 0 else last):
            row, col = divmod(at, stride)
            row_min = min(row_min, row)
            row_max = max(row_max, row)
            col_min = min(col_min, col)
            col_max = max(col_max, col)

    # Read the marks back in row-major order (sorted and unique) and clear them, a word of
    # eight marks at a time: most of the bounding box is not seen.
    # Room for the seven writes past the last cell that a word's branchless loop makes.
    seen = np.empty(count + 7, dtype=np.int64)
    values = np.empty(count + 7, dtype=np.int8)
    n = 0
    for row in range(row_min, row_max + 1):
        flat = (iy0 - reach + row) * width + ix0 - reach
        for word in range(col_min // 8, col_max // 8 + 1):
            if words[row, word] == 0:
                continue
            for col in range(8 * word, 8 * word + 8):
                mark = marks[row, col]
                seen[n] = flat + col
                values[n] = FREE if mark == _SEEN_FREE else OCCUPIED
                n += mark != _NONE
            words[row, word] = 0
    return seen[:count], values[:count]
