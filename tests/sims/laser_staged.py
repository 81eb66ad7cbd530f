"""The laser's vectorised walk in stages, as it was before the walk was compiled: the
baseline that benchmarks/bench_laser.py times the compiled walk against.

Each ray walks the cells it crosses in order (Amanatides & Woo, "A Fast Voxel Traversal
Algorithm for Ray Tracing", Eurographics 1987, §3), vectorised over rays and crossings
instead of stepped: along a ray the crossings of vertical grid lines happen at
``t = tMaxX + k·tDeltaX`` and those of horizontal lines at ``t = tMaxY + m·tDeltaY``; the
cell entered at a vertical crossing has column ``ix0 + stepX·(k+1)`` and row
``iy0 + stepY·n`` where ``n`` counts the horizontal crossings not after it (and
symmetrically). The first crossing into a non-free cell ends the ray; crossings before it
are the cells the ray passed.

Most rays in a building stop at a wall well before the range, so the crossings are walked
in stages (:func:`walk_rays`), and the arrays of a stage live in a reused
:class:`Workspace`: numpy temporaries above malloc's mmap threshold (128 KiB) cost a page
fault per page on every use, which made the walk of all crossings spend half its time in
the kernel. :class:`StagedScanner` is ``LaserScanner.scan`` on this walk.
"""

from __future__ import annotations

import itertools
import math
import threading
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gridmap.occupancy import OccupancyMap
from protocol.grid import FREE, OCCUPIED, UNKNOWN
from sims.laser import LaserConfig

# Direction components below this are treated as parallel to the grid lines.
_MIN_COMPONENT = 1e-12
# Crossings per axis that the first stages walk; the next stage walks the rest in range.
_STAGES = (48, 96)
# Rows of the per-column parameters of the crossings (see _crossings).
_T0, _DT, _OTHER_T0, _OTHER_DT, _STRIDE, _ACROSS, _CONST, _IN_RANGE = range(8)


@dataclass(frozen=True, slots=True)
class Walk:
    """Cells seen by the rays: flat indices into the padded grid, and their bounds.

    ``free`` (a view into the workspace, valid until its next walk) may repeat cells; the
    rows and columns are of the padded grid and bound every cell of ``free`` and ``hit``.
    """

    free: npt.NDArray[np.intp]
    hit: npt.NDArray[np.intp]
    row_min: int
    row_max: int
    col_min: int
    col_max: int


class Workspace:
    """Reused arrays of a walk, grown on demand: one per thread (a walk writes into it)."""

    def __init__(self) -> None:
        """Empty buffers; the first walks size them."""
        self._size = 0
        self._k = np.empty(0, dtype=np.float64)
        self._t = np.empty(0, dtype=np.float64)
        self._f = np.empty(0, dtype=np.float64)
        self._value = np.empty(0, dtype=np.int8)
        self._mask = np.empty(0, dtype=np.bool_)
        self._free = np.empty(0, dtype=np.intp)
        self._steps = np.arange(0, dtype=np.float64)

    def stage(self, rows: int, width: int) -> tuple[npt.NDArray[np.float64], ...]:
        """The k, t and f arrays of a stage of ``rows`` x ``width`` crossings."""
        size = rows * width
        if size > self._size:
            self._size = size
            self._k, self._t, self._f = (np.empty(size, dtype=np.float64) for _ in range(3))
            self._value = np.empty(size, dtype=np.int8)
            self._mask = np.empty(size, dtype=np.bool_)
        if width > len(self._steps):
            self._steps = np.arange(width, dtype=np.float64)
        shape = (rows, width)
        return (
            self._k[:size].reshape(shape),
            self._t[:size].reshape(shape),
            self._f[:size].reshape(shape),
            self._steps[:width],
        )

    def value_and_mask(
        self, rows: int, width: int
    ) -> tuple[npt.NDArray[np.int8], npt.NDArray[np.bool_]]:
        """The cell values and a boolean mask of the stage last sized."""
        size = rows * width
        return self._value[:size].reshape(rows, width), self._mask[:size].reshape(rows, width)

    def free(self, used: int, more: int) -> npt.NDArray[np.intp]:
        """The seen-cell buffer, holding ``used`` cells, with room for ``more``."""
        if used + more > len(self._free):
            grown = np.empty(max(2 * len(self._free), used + more), dtype=np.intp)
            grown[:used] = self._free[:used]
            self._free = grown
        return self._free


def walk_rays(
    *,
    padded: npt.NDArray[np.int8],
    padded_width: int,
    base: int,
    gx: float,
    gy: float,
    angles: npt.NDArray[np.float64],
    range_cells: float,
    workspace: Workspace,
) -> Walk:
    """Walk every ray from grid point (gx, gy) up to range_cells or its first non-free cell.

    ``padded`` is the flattened truth grid with an UNKNOWN margin wider than the range, and
    ``base`` the flat index of the sensor cell in it.

    A stage takes the next crossings of both axes of the rays still going, and a ray is done
    once it blocks, or runs out of range, before the nearer of its two last crossings
    (``reach``): every crossing after the stage lies at or beyond ``reach``, so the ray sees
    what a walk of all its crossings sees. A ray not done has seen every crossing before
    ``reach`` (none of them blocks), and its next stage starts at its first crossing at or
    after ``reach`` on each axis.
    """
    n = len(angles)
    n_k = math.ceil(range_cells) + 1
    every = _crossings(gx, gy, angles, padded_width=padded_width, base=base, n_k=n_k,
                       range_cells=range_cells)  # fmt: skip
    after_range = math.nextafter(range_cells, math.inf)
    columns = np.arange(2 * n)
    rays = columns[:n]
    start = np.zeros(2 * n, dtype=np.float64)
    free = workspace.free(0, 1)
    free[0] = base
    used = 1
    ends: list[npt.NDArray[np.intp]] = [np.array([base], dtype=np.intp)]
    blocks: list[npt.NDArray[np.intp]] = []
    for stage in itertools.count():
        m = len(rays)
        params = every if m == n else every[:, np.concatenate([rays, rays + n])]
        width = _width(params, start, stage, n_k)
        t, flat, value = _walk(params, start, width, n_k, padded, workspace=workspace)
        local = columns[: 2 * m]
        first, arg = _first_block(t, value, range_cells, local, workspace)
        y_blocks = first[m:] <= first[:m]
        t_block = np.minimum(first[:m], first[m:])
        reach = np.minimum(t[:m, -1], t[m:, -1])
        done = (t_block < reach) | (range_cells < reach)

        # A done ray sees its crossings in range and before the block; at a tie the
        # horizontal crossing comes first, so it is seen if an x-crossing blocks (a y
        # distance up to the block: below the next float after it). A ray not done sees
        # every crossing before reach.
        cut = np.where(done, t_block, reach)
        cut_y = np.where(done & ~y_blocks, np.nextafter(cut, np.inf), cut)
        limit = np.minimum(np.concatenate([cut, cut_y]), after_range)
        _, seen = workspace.value_and_mask(2 * m, width)
        np.less(t, limit[:, None], out=seen)
        count = seen.sum(axis=1)
        total = int(count.sum())
        free = workspace.free(used, total)
        free[used : used + total] = flat[seen]  # faster than np.compress(..., out=)
        used += total
        # Both coordinates move one way along a column, so its last cell seen, the sensor
        # and the hits bound every cell seen.
        some = count > 0
        ends.append(flat[local[some], count[some] - 1])
        # The cell that stopped each done ray (occupied or unknown: told apart at the end).
        row = np.where(y_blocks, local[m:], local[:m])[done & (t_block < np.inf)]
        blocks.append(flat[row, arg[row]])
        going = ~done
        if not going.any():
            break
        rays = rays[going]
        start = (start + count)[np.concatenate([going, going])]

    hit = np.concatenate(blocks)
    hit = hit[padded[hit] == OCCUPIED]
    row_of, col_of = np.divmod(np.concatenate([*ends, hit]), padded_width)
    return Walk(
        free=free[:used],
        hit=hit,
        row_min=int(row_of.min()),
        row_max=int(row_of.max()),
        col_min=int(col_of.min()),
        col_max=int(col_of.max()),
    )


def _crossings(
    gx: float, gy: float, angles: npt.NDArray[np.float64], *, padded_width: int, base: int,
    n_k: int, range_cells: float,
) -> npt.NDArray[np.float64]:  # fmt: skip
    """The grid-line crossings of rays from grid point (gx, gy), whose cell is ``base``: one
    column per ray and axis (the x columns of the rays, then their y columns), one row per
    parameter.

    The k-th crossing of a column is ``T0 + k·DT`` cells along the ray (Amanatides & Woo's
    tMax and tDelta). The cell it enters is k + 1 steps along the column's axis and, along
    the other, as many steps as the other axis has crossings before it: ``floor(r) + 1``
    for an x column (crossings at or before it: ties step y first) and ``ceil(r)`` for a y
    column, where ``r = (t - t0') / dt'`` with the other axis's ``t0'`` and ``dt'``. A y
    column keeps ``-dt'`` in OTHER_DT, so with ``f = floor(r)`` of either kind the count is
    ``f + 1`` or ``-f`` (IEEE division and floor are symmetric under negation: this is
    exactly ``ceil``). The count is clipped to ``[0, n_k]``: within the range the top
    never binds (``r <= t <= range`` as ``t0' >= 0`` and ``dt' >= 1``) and neither does
    the bottom for an x column (``r >= -t0'/dt' >= -1`` as ``t >= 0`` and
    ``t0' <= dt'``), so only a y column's ``ceil(r) >= 0`` is applied; past the range a
    cell may lie off the padded grid, where :func:`_walk` clips the lookup and nothing reads
    it (a block past the range is no block). The cell's flat index in the padded grid is
    ``CONST + k·STRIDE + f·ACROSS``. IN_RANGE estimates how many crossings lie within the
    range.
    """
    n = len(angles)
    d = np.stack([np.cos(angles), np.sin(angles)])
    g = np.array([[gx], [gy]])
    i0 = np.floor(g)
    unit = np.array([[1.0], [float(padded_width)]])
    mag = np.maximum(np.abs(d), _MIN_COMPONENT)
    p = np.empty((8, 2, n), dtype=np.float64)
    np.divide(np.where(d < 0, g - i0, i0 + 1.0 - g), mag, out=p[_T0])
    np.divide(1.0, mag, out=p[_DT])
    p[_OTHER_T0] = p[_T0, ::-1]
    p[_OTHER_DT, 0] = p[_DT, 1]
    np.negative(p[_DT, 0], out=p[_OTHER_DT, 1])
    np.copyto(p[_STRIDE], np.where(d < 0, -unit, unit))
    p[_ACROSS, 0] = p[_STRIDE, 1]
    np.negative(p[_STRIDE, 0], out=p[_ACROSS, 1])
    p[_CONST, 0] = p[_STRIDE, 0] + p[_STRIDE, 1]
    p[_CONST, 1] = p[_STRIDE, 1]
    p[_CONST] += float(base)
    np.floor((range_cells - p[_T0]) / p[_DT], out=p[_IN_RANGE])
    p[_IN_RANGE] += 1.0
    return p.reshape(8, 2 * n)


def _width(
    params: npt.NDArray[np.float64], start: npt.NDArray[np.float64], stage: int, n_k: int
) -> int:
    """How many crossings per column a stage walks.

    The first stages walk :data:`_STAGES`; the next walks the crossings left in range (an
    estimate) and one past; any stage after that walks every crossing left, up to ``n_k``,
    where every ray has passed its range. No stage walks past the estimate.
    """
    left = int(np.max(params[_IN_RANGE] - start)) + 2
    if stage < len(_STAGES):
        return max(1, min(_STAGES[stage], left))
    full = n_k + 1 - int(start.min())
    return max(1, min(left, full)) if stage == len(_STAGES) else full


def _walk(
    params: npt.NDArray[np.float64],
    start: npt.NDArray[np.float64],
    width: int,
    n_k: int,
    padded: npt.NDArray[np.int8],
    *,
    workspace: Workspace,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.intp], npt.NDArray[np.int8]]:
    """Crossings ``start`` to ``start + width - 1`` of each column of ``params`` (k clipped
    to ``n_k``, past the range): their distances, the flat indices of the cells they enter,
    and those cells' values (see :func:`_crossings`); one row per column, in the workspace.
    """
    col = params[:, :, None]
    k, t, f, steps = workspace.stage(len(start), width)
    np.add(start[:, None], steps[None, :], out=k)
    if start.max() + width - 1 > n_k:
        np.minimum(k, float(n_k), out=k)
    np.multiply(k, col[_DT], out=t)
    np.add(col[_T0], t, out=t)
    np.subtract(t, col[_OTHER_T0], out=f)
    np.divide(f, col[_OTHER_DT], out=f)
    np.floor(f, out=f)
    y = len(start) // 2
    np.minimum(f[y:], 0.0, out=f[y:])  # a y column's count ceil(r) = -f is at least 0
    f *= col[_ACROSS]
    k *= col[_STRIDE]
    f += k
    f += col[_CONST]
    flat = k.view(np.intp)  # k is spent: its memory takes the indices
    np.copyto(flat, f, casting="unsafe")  # exact: f holds whole numbers
    value, _ = workspace.value_and_mask(len(start), width)
    np.take(padded, flat, out=value, mode="clip")  # cells past the range may be off the grid
    return t, flat, value


def _first_block(
    t: npt.NDArray[np.float64],
    value: npt.NDArray[np.int8],
    range_cells: float,
    local: npt.NDArray[np.intp],
    workspace: Workspace,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.intp]]:
    """Per row, the distance of its first crossing into a non-free cell within range (inf
    if none) and that crossing's column; distances grow along each row."""
    _, nonfree = workspace.value_and_mask(*t.shape)
    np.not_equal(value, FREE, out=nonfree)
    arg = nonfree.argmax(axis=1)
    t_first = t[local, arg]
    blocks = nonfree[local, arg] & (t_first <= range_cells)
    return np.where(blocks, t_first, np.inf), arg


class StagedScanner:
    """LaserScanner.scan on the staged walk (a pose on the grid, not validated)."""

    def __init__(self, config: LaserConfig) -> None:
        """Keep the configuration and precompute the ray offsets."""
        self.config = config
        self._offsets = config.ray_offsets_rad()
        self._cache: tuple[OccupancyMap, npt.NDArray[np.int8], int] | None = None
        self._local = threading.local()

    def scan(
        self, truth: OccupancyMap, x_m: float, y_m: float, yaw_rad: float
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int8]]:
        """Cells observed from a pose: passed cells FREE, the cell that stops a ray OCCUPIED."""
        geo = truth.geometry
        gx = (x_m - geo.origin_x_m) / geo.resolution_m
        gy = (y_m - geo.origin_y_m) / geo.resolution_m
        ix0, iy0 = math.floor(gx), math.floor(gy)
        start_value = int(truth.cells[iy0, ix0])
        if start_value != FREE:
            # Inside a wall every ray is blocked at once; in unknown space nothing is seen.
            if start_value == OCCUPIED:
                return (
                    np.array([geo.flat_index(ix0, iy0)], dtype=np.int64),
                    np.array([OCCUPIED], dtype=np.int8),
                )
            return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int8)

        range_cells = self.config.range_m / geo.resolution_m
        padded, pad = self._padded(truth, range_cells)
        padded_width = geo.width + 2 * pad
        local = self._local
        if getattr(local, "workspace", None) is None:
            local.workspace = Workspace()
        walk = walk_rays(
            padded=padded,
            padded_width=padded_width,
            base=(iy0 + pad) * padded_width + ix0 + pad,
            gx=gx,
            gy=gy,
            angles=yaw_rad + self._offsets,
            range_cells=range_cells,
            workspace=local.workspace,
        )

        # Mark the cells in rows of the padded grid around the sensor (padded indices need
        # no division there) and read the marks of the cells' bounding box back in
        # row-major order: sorted and unique without a sort.
        reach = math.ceil(range_cells) + 2  # no cell seen is farther from the sensor
        marks = self._marks(2 * reach + 1, padded_width)
        top = iy0 + pad - reach  # the padded row of the marks' first row
        free = walk.free
        np.subtract(free, top * padded_width, out=free)
        marks.ravel()[free] = True
        marks.ravel()[walk.hit - top * padded_width] = True
        rows = slice(walk.row_min - top, walk.row_max - top + 1)
        window = marks[rows, walk.col_min : walk.col_max + 1]
        cols = walk.col_max - walk.col_min + 1
        box = np.array(window)  # contiguous: flatnonzero scans it fast
        window[...] = False
        cells = np.flatnonzero(box)
        # A box (row, column) as a map flat index: rows are geo.width apart in the map.
        cells += (cells // cols) * (geo.width - cols)
        cells += (walk.row_min - pad) * geo.width + walk.col_min - pad
        values = np.full(len(cells), FREE, dtype=np.int8)
        hit_row, hit_col = np.divmod(walk.hit, padded_width)
        values[np.searchsorted(cells, (hit_row - pad) * geo.width + hit_col - pad)] = OCCUPIED
        return cells.astype(np.int64, copy=False), values

    def _padded(self, truth: OccupancyMap, range_cells: float) -> tuple[npt.NDArray[np.int8], int]:
        """The truth grid, flattened, with an UNKNOWN margin wider than the laser range."""
        if self._cache is None or self._cache[0] is not truth:
            pad = math.ceil(range_cells) + 3
            grid = np.pad(truth.cells, pad, constant_values=UNKNOWN).ravel()
            self._cache = (truth, grid, pad)
        return self._cache[1], self._cache[2]

    def _marks(self, rows: int, width: int) -> npt.NDArray[np.bool_]:
        """This thread's cleared marks: ``rows`` rows of the padded grid."""
        marks: npt.NDArray[np.bool_] | None = getattr(self._local, "marks", None)
        if marks is None or marks.shape != (rows, width):
            marks = np.zeros((rows, width), dtype=np.bool_)
            self._local.marks = marks
        return marks
