"""A GTSP as PyVRP problem data: mutually exclusive client groups, one per cluster.

PyVRP (Wouters et al., MIT licence) visits exactly one client of each required client group;
a GTSP cluster becomes a group of clients, one per vertex of the cluster. Clusters that
overlap (the watchman reduction, thesis §2.4) get disjoint groups of *copies*: every copy
of a vertex is a client at that vertex's location, and copies of one vertex are 0 apart, so
visiting one viewpoint for two targets costs nothing extra (the node-copy step of thesis
§2.4 step 3). Every cost is an integer (PyVRP's distances are): costs are scaled to
``resolution`` for the longest arc and rounded, integer costs (GTSPLIB) are used as they are.

Closed tours (GTSPLIB, no depots): every vertex of the smallest cluster is a depot with one
vehicle, and a fixed cost above any tour makes one vehicle the cheapest: the tour through
the clients of the other clusters, from and back to its depot.

Robots with depots: robot ``r`` is vehicle ``r`` from its own start depot ``S_r``. Its first
visit must be the required *token* client ``T_r`` (reached at cost 0 from ``S_r`` and from
nowhere else), so every robot is used even with an empty route, whose cost is then
``direct[r, q]`` as in :class:`~coordinator.watchman.gtsp.DepotCosts`. With fixed pairing
vehicle ``r`` ends at depot ``F_r``; with free pairing every vehicle ends at one dummy depot
reached only from the required *finish* clients ``Q_q``, and a finish client leads only to
it, so each robot passes exactly one finish and each finish is used once. Arcs outside this
structure cost ``forbidden``, more than any feasible solution, and the decoder checks that
none was used.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pyvrp import Client, ClientGroup, Depot, Location, ProblemData, VehicleType

from coordinator.watchman.gtsp import GtspInstance, Pairing

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
# Client kinds: a copy of a GTSP vertex, a robot's start token, a finish depot.
VERTEX, TOKEN, FINISH = 0, 1, 2


@dataclass(frozen=True, slots=True)
class PyVrpModel:
    """PyVRP data for one GTSP and what decoding its solutions needs.

    Attributes:
        data: the PyVRP problem.
        scale: integer cost per unit of real cost.
        exact_costs: the integer costs are the real ones (no rounding).
        forbidden: cost of an arc outside the model's structure.
        depot_vertex: GTSP vertex of each depot (closed tours), else ``-1``.
        client_kind: ``VERTEX``, ``TOKEN`` or ``FINISH`` for each client.
        client_value: the vertex, robot or finish depot of each client.
        fixed_cost: fixed cost of a used vehicle (closed tours), else 0.
    """

    data: ProblemData
    scale: float
    exact_costs: bool
    forbidden: int
    depot_vertex: tuple[int, ...]
    client_kind: tuple[int, ...]
    client_value: tuple[int, ...]
    fixed_cost: int


def _scale(inst: GtspInstance, resolution: int) -> tuple[float, bool]:
    parts = [inst.distance]
    if inst.depots is not None:
        parts += [inst.depots.start, inst.depots.finish, inst.depots.direct]
    top = max(float(np.max(p)) for p in parts)
    exact = all(bool(np.all(p == np.round(p))) for p in parts) and top <= resolution
    if exact:
        return 1.0, True
    return (resolution / top if top > 0 else 1.0), False


def _groups(inst: GtspInstance, skip: int | None, first: int) -> tuple[list[int], list[list[int]]]:
    """Copy vertices (one per cluster membership) and each cluster's client indices."""
    verts: list[int] = []
    groups: list[list[int]] = []
    for k, c in enumerate(inst.clusters):
        if k == skip:
            continue
        groups.append(list(range(first + len(verts), first + len(verts) + len(c))))
        verts.extend(c)
    return verts, groups


def build_model(inst: GtspInstance, resolution: int) -> PyVrpModel:
    """PyVRP data for ``inst`` (see the module docstring for the construction)."""
    scale, exact = _scale(inst, resolution)
    if inst.depots is None:
        return _closed(inst, scale, exact)
    return _with_depots(inst, scale, exact)


def _int(a: FloatArray, scale: float) -> IntArray:
    return np.rint(a * scale).astype(np.int64)


def _vertex_block(inst: GtspInstance, rows: list[int], cols: list[int], scale: float) -> IntArray:
    """Scaled costs between vertex copies; copies of one vertex are 0 apart."""
    r, c = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
    block = _int(inst.distance[np.ix_(r, c)], scale)
    block[r[:, None] == c[None, :]] = 0
    return block


def _data(
    n_depots: int,
    kinds: list[int],
    groups: list[list[int]],
    vehicles: list[VehicleType],
    dist: IntArray,
) -> ProblemData:
    n_loc = dist.shape[0]
    locations = [Location(x=0.0, y=0.0) for _ in range(n_loc)]
    depots = [Depot(location=i) for i in range(n_depots)]
    group_of: dict[int, int] = {c: g for g, members in enumerate(groups) for c in members}
    clients = []
    for j, kind in enumerate(kinds):
        g = group_of.get(n_depots + j)
        # Group members are optional clients: the group itself is required.
        required = kind != VERTEX or g is None
        clients.append(Client(location=n_depots + j, required=required, group=g))
    client_groups = [ClientGroup([c - n_depots for c in members]) for members in groups]
    np.fill_diagonal(dist, 0)
    # PyVRP's stubs spell its matrices np.ndarray[int]: a shape numpy's own stubs reject.
    matrices: list[Any] = [dist]
    durations: list[Any] = [np.zeros_like(dist)]
    return ProblemData(locations, clients, depots, vehicles, matrices, durations, client_groups)


def _closed(inst: GtspInstance, scale: float, exact: bool) -> PyVrpModel:
    home = min(range(len(inst.clusters)), key=lambda k: len(inst.clusters[k]))
    homes = list(inst.clusters[home])
    verts, groups = _groups(inst, home, len(homes))
    every = homes + verts
    dist = _vertex_block(inst, every, every, scale)
    top = int(dist.max())
    forbidden = (len(every) + 2) * max(top, 1) + 1  # above any tour's length
    vehicles = [
        VehicleType(num_available=1, start_depot=i, end_depot=i, fixed_cost=forbidden)
        for i in range(len(homes))
    ]
    data = _data(len(homes), [VERTEX] * len(verts), groups, vehicles, dist)
    return PyVrpModel(
        data=data,
        scale=scale,
        exact_costs=exact,
        forbidden=forbidden,
        depot_vertex=tuple(homes),
        client_kind=(VERTEX,) * len(verts),
        client_value=tuple(verts),
        fixed_cost=forbidden,
    )


def _with_depots(inst: GtspInstance, scale: float, exact: bool) -> PyVrpModel:
    depots = inst.depots
    assert depots is not None  # build_model sends closed tours elsewhere
    m = depots.m
    free = inst.pairing is Pairing.FREE and m > 1
    # Locations: start depots, end depots (F_r, or the one dummy end), then clients:
    # tokens, vertex copies, finish clients (free pairing).
    n_ends = 1 if free else m
    n_dep = m + n_ends
    verts, groups = _groups(inst, None, n_dep + m)
    n_fin = m if free else 0
    kinds = [TOKEN] * m + [VERTEX] * len(verts) + [FINISH] * n_fin
    values = list(range(m)) + verts + list(range(n_fin))
    size = n_dep + len(kinds)
    tok = slice(n_dep, n_dep + m)
    vtx = slice(n_dep + m, n_dep + m + len(verts))
    fin = slice(n_dep + m + len(verts), size)
    v = np.asarray(verts, dtype=np.int64)
    start, finish, direct = (
        _int(depots.start, scale),
        _int(depots.finish, scale),
        _int(depots.direct, scale),
    )
    top = max(
        1, int(max(start.max(), finish.max(), direct.max(), _int(inst.distance, scale).max()))
    )
    forbidden = (size + 2) * top + 1
    dist = np.full((size, size), forbidden, dtype=np.int64)
    rows = np.arange(m)
    dist[rows, n_dep + rows] = 0  # S_r -> T_r
    dist[tok, vtx] = start[:, v]
    dist[vtx, vtx] = _vertex_block(inst, verts, verts, scale)
    if free:
        dist[tok, fin] = direct
        dist[vtx, fin] = finish[v, :]
        dist[fin, m] = 0  # Q_q -> the dummy end
    else:
        dist[n_dep + rows, m + rows] = np.diag(direct)  # T_r -> F_r: an empty route
        dist[vtx, m : 2 * m] = finish[v, :]
    vehicles = [
        VehicleType(num_available=1, start_depot=r, end_depot=m if free else m + r)
        for r in range(m)
    ]
    data = _data(n_dep, kinds, groups, vehicles, dist)
    return PyVrpModel(
        data=data,
        scale=scale,
        exact_costs=exact,
        forbidden=forbidden,
        depot_vertex=(-1,) * n_dep,
        client_kind=tuple(kinds),
        client_value=tuple(values),
        fixed_cost=0,
    )
