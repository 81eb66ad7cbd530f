"""The UGV graph of Dewan et al. 2013 §IV (Eq. 9–11): distances, weights, trigger, team count.

Each vertex is a UGV position; every pair is joined by an edge of weight
``w_ij = exp(-d_ij)`` (Eq. 9), where ``d_ij`` is the straight-line distance when the two see
each other and the path length when a wall hides one from the other (Eq. 10). The total
pairwise distance ``D`` (Eq. 11) triggers team formation, and the number of teams is guessed
from the UGVs that are farther apart than a threshold (:func:`guess_team_count`).

Units: ``d`` is in metres, as the paper's maps are. ``exp(-d)`` with ``d`` in metres spans
many orders of magnitude (two UGVs 20 m apart weigh 2e-9 of two side by side), so Eq. 9 is
generalised to ``exp(-d / length_scale_m)``; ``length_scale_m = 1`` is the paper's. METIS
needs positive integer weights: :func:`metis_weights` says how they are scaled and floored.

Pure functions on arrays: no bus, no map state. The caller brings its own line of sight and
path lengths, or uses :func:`ugv_visibility` and :func:`planner_path_lengths`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from coordinator.errors import CoordinatorError
from coordinator.ugv_paths import piece_path_lengths
from coordinator.visibility import pair_sight
from gridmap.coarse_planner import CoarsePlanner
from protocol.grid import GridGeometry

__all__ = [
    "METIS_MAX_WEIGHT",
    "PathLengths",
    "TeamError",
    "UgvGraph",
    "edge_weights",
    "guess_team_count",
    "metis_weights",
    "pair_distances",
    "planner_path_lengths",
    "total_distance",
    "ugv_visibility",
]

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: The integer weight of the heaviest edge (the closest pair). METIS's idx_t is 64-bit in
#: pymetis, so n(n-1) edges of 2^30 stay far from overflow for any fleet size used here.
METIS_MAX_WEIGHT = 1 << 30

#: ``p_ij`` of Eq. 10: an ``(n, n)`` matrix of path lengths in metres, or a callable
#: ``(i, j) -> metres`` asked only for the pairs that do not see each other.
PathLengths = FloatArray | Callable[[int, int], float]


class TeamError(CoordinatorError):
    """Team formation was given invalid input (positions, distances, thresholds, members)."""


def _positions(positions_m: npt.ArrayLike) -> FloatArray:
    xy = np.asarray(positions_m, dtype=np.float64)
    if xy.size == 0:
        return np.zeros((0, 2))
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise TeamError(f"positions_m must have shape (n, 2), got {xy.shape}")
    bad = ~np.isfinite(xy).all(axis=1)
    if bool(bad.any()):
        i = int(np.flatnonzero(bad)[0])
        raise TeamError(f"positions_m[{i}] must be finite, got {tuple(xy[i].tolist())}")
    return xy


def ugv_visibility(
    blocked: BoolArray,
    geometry: GridGeometry,
    positions_m: npt.ArrayLike,
    *,
    range_m: float = math.inf,
) -> BoolArray:
    """``vib_ij`` of Eq. 10: which UGVs see each other (line of sight within ``range_m``).

    Args:
        blocked: ``[iy, ix]`` cells that block sight (walls).
        geometry: the grid's geometry (positions are in its frame, metres).
        positions_m: ``(n, 2)`` UGV positions.
        range_m: greatest distance seen; ``inf`` for line of sight alone.

    Returns:
        ``(n, n)`` symmetric bool, true on the diagonal.
    """
    xy = _positions(positions_m)
    if not (range_m >= 0 and not math.isnan(range_m)):
        raise TeamError(f"range_m must be >= 0 (inf for no limit), got {range_m}")
    if blocked.shape != (geometry.height, geometry.width):
        raise TeamError(
            f"blocked must have shape {(geometry.height, geometry.width)}, got {blocked.shape}"
        )
    cells = [geometry.world_to_cell(float(x), float(y)) for x, y in xy]
    for i, (ix, iy) in enumerate(cells):
        if not geometry.contains(ix, iy):
            raise TeamError(
                f"UGV {i} at {tuple(xy[i].tolist())} m lies off the "
                f"{geometry.width} x {geometry.height} grid"
            )
    # pair_sight takes a finite range in cells; the grid's diagonal bounds every segment.
    diagonal_cells = math.hypot(geometry.width, geometry.height)
    range_cells = min(range_m / geometry.resolution_m, diagonal_cells)
    # Sight is mutual: each pair is traced once, from the lower index (half the segments),
    # all pairs in one array pass.
    n = len(cells)
    first, second = np.triu_indices(n, k=1)
    ends = np.array(cells, dtype=np.intp).reshape(-1, 2)
    seen = np.zeros((n, n), dtype=bool)
    seen[first, second] = pair_sight(blocked, ends[first], ends[second], range_cells=range_cells)
    seen |= seen.T
    np.fill_diagonal(seen, True)  # a UGV on a blocked cell sees nobody, but is itself
    return seen


def planner_path_lengths(
    planner: CoarsePlanner, positions_m: npt.ArrayLike, *, needed: BoolArray | None = None
) -> FloatArray:
    """``p_ij`` of Eq. 10 from a :class:`~gridmap.coarse_planner.CoarsePlanner` (metres).

    The planner must already hold the current map (``planner.update(cells)``). Each UGV starts
    from the passable cell nearest its position; ``inf`` where no path exists. The lengths
    are the planner's distance-field costs (``planner.distances(starts).costs(starts)``, bit
    for bit), computed by :func:`~coordinator.ugv_paths.piece_path_lengths`: one Dijkstra per
    connected piece of the map that holds a UGV, from the UGVs that need a length only.

    Args:
        planner: the planner on the map the UGVs move on.
        positions_m: ``(n, 2)`` UGV positions.
        needed: ``(n, n)`` bool, the pairs whose length is asked (Eq. 10 needs only the pairs
            that do not see each other); None for every pair. Only UGVs in a needed pair are
            Dijkstra sources (each source's field is its own, so a needed pair's length is
            what the full matrix holds); pairs not needed are NaN (not computed), the
            diagonal 0.
    """
    xy = _positions(positions_m)
    n = len(xy)
    if needed is not None and needed.shape != (n, n):
        raise TeamError(f"needed must have shape {(n, n)}, got {needed.shape}")
    ask = np.ones((n, n), dtype=bool) if needed is None else needed.astype(bool)
    involved: BoolArray = np.asarray(ask.any(axis=1) | ask.any(axis=0))
    starts = [
        planner.start_cell(float(xy[i, 0]), float(xy[i, 1])) if involved[i] else None
        for i in range(n)
    ]
    lengths = piece_path_lengths(planner.coarse, starts, ask)
    if needed is not None:
        lengths[~ask] = np.nan
    np.fill_diagonal(lengths, 0.0)
    return lengths


def pair_distances(
    positions_m: npt.ArrayLike,
    *,
    visible: BoolArray | None = None,
    path_lengths_m: PathLengths | None = None,
) -> FloatArray:
    """``d_ij`` of Eq. 10 in metres: straight line if visible, else the path length.

    Args:
        positions_m: ``(n, 2)`` UGV positions.
        visible: ``(n, n)`` ``vib_ij``; None: every pair sees each other (open space).
        path_lengths_m: ``p_ij`` for the pairs that do not see each other (``inf`` where
            there is no path: such a pair gets no edge); needed when any pair is occluded.

    Returns:
        ``(n, n)`` symmetric, zero diagonal. Path lengths from a planner differ slightly with
        direction; the shorter of ``p_ij`` and ``p_ji`` is used, as either path joins the two
        on an undirected grid.
    """
    xy = _positions(positions_m)
    n = len(xy)
    euclid: FloatArray = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=2).astype(np.float64)
    if visible is None:
        return euclid
    if visible.shape != (n, n) or visible.dtype != np.bool_:
        raise TeamError(
            f"visible must be a bool array of shape {(n, n)}, got {visible.dtype} {visible.shape}"
        )
    occluded = ~(visible & visible.T)
    np.fill_diagonal(occluded, False)
    if not bool(occluded.any()):
        return euclid
    if path_lengths_m is None:
        i, j = (int(v) for v in np.argwhere(occluded)[0])
        raise TeamError(
            f"UGVs {i} and {j} do not see each other: path_lengths_m must give their path "
            "length (Eq. 10)"
        )
    paths = _path_matrix(path_lengths_m, occluded)
    paths = np.minimum(paths, paths.T)
    return np.where(occluded, paths, euclid)


def _path_matrix(path_lengths_m: PathLengths, occluded: BoolArray) -> FloatArray:
    n = len(occluded)
    if callable(path_lengths_m):
        paths = np.zeros((n, n))
        for i, j in np.argwhere(occluded):
            paths[i, j] = float(path_lengths_m(int(i), int(j)))
    else:
        paths = np.asarray(path_lengths_m, dtype=np.float64)
        if paths.shape != (n, n):
            raise TeamError(f"path_lengths_m must have shape {(n, n)}, got {paths.shape}")
    needed = paths[occluded]
    if bool(np.isnan(needed).any()) or bool((needed < 0).any()):
        i, j = (int(v) for v in np.argwhere(occluded & ~(paths >= 0))[0])
        raise TeamError(
            f"path length from UGV {i} to UGV {j} must be >= 0 or inf, got {paths[i, j]}"
        )
    return paths


def total_distance(distances_m: FloatArray) -> float:
    """``D`` of Eq. 11: the sum of ``d_ij`` over unordered pairs ``i < j`` (metres).

    Eq. 11 writes ``sum_ij``; each pair is counted once (the sum over ordered pairs would be
    twice this, which only rescales the threshold). ``inf`` when some pair has no path.
    """
    return float(np.triu(distances_m, k=1).sum())


def guess_team_count(distances_m: FloatArray, split_distance_m: float) -> int:
    """The paper's initial guess on the number of teams (§IV), between 1 and ``n``.

    §IV: "Using d_ij we find UGVs that are farthest away from each other beyond a threshold
    and arrive at an initial guess on the number of partitions." The text does not say how
    the UGVs are found. tandem reads it as a set of UGVs that are pairwise farther apart than
    the threshold, found farthest first: start from the two UGVs farthest apart, then keep
    adding the UGV farthest from every one already chosen while that distance exceeds
    ``split_distance_m``. The count is the guess: each chosen UGV is too far from the
    others to share a team with them, and choosing farthest first makes the set a spread of
    the fleet rather than of one crowded corner. Ties go to the lowest index, so the guess is
    deterministic. No pair beyond the threshold gives 1.
    """
    if not (math.isfinite(split_distance_m) and split_distance_m >= 0):
        raise TeamError(f"split_distance_m must be a finite number >= 0, got {split_distance_m}")
    n = len(distances_m)
    if n < 2:
        return n
    # argmax returns the first maximum in row-major order: the lowest (i, j) among ties.
    i, j = np.unravel_index(int(np.argmax(np.triu(distances_m, k=1))), distances_m.shape)
    if not distances_m[i, j] > split_distance_m:
        return 1
    taken = np.zeros(n, dtype=bool)
    taken[[i, j]] = True
    count = 2
    nearest_chosen = np.minimum(distances_m[i], distances_m[j])
    while count < n:
        far = np.where(taken, -np.inf, nearest_chosen)
        v = int(np.argmax(far))
        if not far[v] > split_distance_m:
            break
        taken[v] = True
        count += 1
        nearest_chosen = np.minimum(nearest_chosen, distances_m[v])
    return count


def edge_weights(distances_m: FloatArray, length_scale_m: float = 1.0) -> FloatArray:
    """``w_ij = exp(-d_ij / length_scale_m)`` (Eq. 9; the paper's is ``length_scale_m = 1``).

    The diagonal is 0 (no self-loops). Weights underflow to 0.0 in float64 beyond about
    745 length scales, and are exactly 0 where ``d`` is ``inf``.
    """
    _check_scale(length_scale_m)
    with np.errstate(under="ignore"):
        weights = np.exp(-distances_m / length_scale_m)
    np.fill_diagonal(weights, 0.0)
    return weights


def metis_weights(distances_m: FloatArray, length_scale_m: float = 1.0) -> IntArray:
    """Eq. 9 as the positive integer edge weights METIS needs.

    The closest pair (smallest off-diagonal ``d``, ``d_min``) gets :data:`METIS_MAX_WEIGHT`
    and every other pair ``round(METIS_MAX_WEIGHT * exp(-(d - d_min) / length_scale_m))``:
    a common factor ``exp(d_min / L)`` times Eq. 9, which leaves the order of every cut as
    it is. Computing ``d - d_min`` first keeps float64 from underflowing however far apart
    the fleet is.

    Underflow: a pair more than ``L * ln(2^30)`` (about 20.8 length scales, 20.8 m at the
    paper's scale) farther than ``d_min`` would round to 0, which METIS does not accept and
    which would drop the edge of a pair that can reach each other; its weight is floored at
    1. So all such pairs weigh the same (2^-30 of the closest pair, at most n(n-1)/2 * 2^-30
    of it in all): the partition still separates them first, but does not rank them among
    themselves. Pairs with no path (``d = inf``) get weight 0: no edge.

    Returns:
        ``(n, n)`` int64, symmetric, zero diagonal.
    """
    _check_scale(length_scale_m)
    n = len(distances_m)
    weights = np.zeros((n, n), dtype=np.int64)
    off = ~np.eye(n, dtype=bool)
    finite = off & np.isfinite(distances_m)
    if not bool(finite.any()):
        return weights
    d_min = float(distances_m[finite].min())
    with np.errstate(under="ignore"):
        scaled = METIS_MAX_WEIGHT * np.exp(-(distances_m[finite] - d_min) / length_scale_m)
    weights[finite] = np.clip(np.rint(scaled), 1, METIS_MAX_WEIGHT).astype(np.int64)
    return weights


def _check_scale(length_scale_m: float) -> None:
    if not (math.isfinite(length_scale_m) and length_scale_m > 0):
        raise TeamError(f"length_scale_m must be a finite number > 0, got {length_scale_m}")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class UgvGraph:
    """The graph G = (V, E) of §IV for one iteration.

    Attributes:
        ugv_ids: vertex names, unique, in the caller's order.
        distances_m: ``(n, n)`` ``d_ij`` of Eq. 10 (symmetric, zero diagonal, ``inf``: no path).
        length_scale_m: the ``L`` of ``exp(-d / L)``; 1 is the paper's Eq. 9.
    """

    ugv_ids: tuple[str, ...]
    distances_m: FloatArray
    length_scale_m: float = 1.0

    def __post_init__(self) -> None:
        n = len(self.ugv_ids)
        if len(set(self.ugv_ids)) != n:
            raise TeamError(f"ugv_ids must be unique, got {self.ugv_ids}")
        d = self.distances_m
        if d.shape != (n, n):
            raise TeamError(f"distances_m must have shape {(n, n)}, got {d.shape}")
        if bool(np.isnan(d).any()) or bool((d < 0).any()):
            raise TeamError("distances_m must be >= 0 or inf, never NaN")
        if not np.array_equal(d, d.T) or bool(np.diagonal(d).any()):
            raise TeamError("distances_m must be symmetric with a zero diagonal")
        _check_scale(self.length_scale_m)

    @classmethod
    def from_positions(
        cls,
        ugv_ids: Sequence[str],
        positions_m: npt.ArrayLike,
        *,
        visible: BoolArray | None = None,
        path_lengths_m: PathLengths | None = None,
        length_scale_m: float = 1.0,
    ) -> UgvGraph:
        """The graph of Eq. 9–10 from positions (see :func:`pair_distances`)."""
        xy = _positions(positions_m)
        if len(xy) != len(ugv_ids):
            raise TeamError(f"positions_m gives {len(xy)} positions for {len(ugv_ids)} UGVs")
        distances = pair_distances(xy, visible=visible, path_lengths_m=path_lengths_m)
        return cls(ugv_ids=tuple(ugv_ids), distances_m=distances, length_scale_m=length_scale_m)

    @property
    def weights(self) -> FloatArray:
        """Eq. 9 weights ``exp(-d / L)`` (float, zero diagonal)."""
        return edge_weights(self.distances_m, self.length_scale_m)

    @property
    def integer_weights(self) -> IntArray:
        """The weights METIS is given (:func:`metis_weights`)."""
        return metis_weights(self.distances_m, self.length_scale_m)

    @property
    def total_distance_m(self) -> float:
        """``D`` of Eq. 11."""
        return total_distance(self.distances_m)
