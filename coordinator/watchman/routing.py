"""Heuristic GTSP solver: OR-Tools vehicle routing, a small portfolio of two models.

* ``copies``: each cluster gets its own copies of its vertices (the node-copy step of thesis
  §2.4 step 3, without the ``α`` penalty, see ``noon_bean``); a mandatory disjunction makes
  the search visit exactly one copy per cluster, and copies of the same vertex are 0 apart,
  so a route's cost is the length of the walk through the chosen viewpoints.
* ``active``: one node per vertex, each optional, with the constraint "at least one active
  vertex per cluster" on the routing model's active variables. It moves one viewpoint in or
  out at a time, where ``copies`` must move every copy of a viewpoint; each model finds
  solutions the other misses (measured on the thesis-sized instances), so both run, with
  two first-solution strategies each, sharing the time limit, and the best is kept.

Each robot is a vehicle with its own start and end node. Free pairing of finish depots
(interchangeable depots) uses a shared dummy end reached only from the finish depots, which
are mandatory nodes. Closed tours (GTSPLIB) use one vehicle per vertex of the smallest
cluster, each based at that vertex, with a fixed cost per used vehicle so that one is used.

Why OR-Tools: Apache-2.0, installed, expresses clusters and per-robot depots directly and
never aborts the interpreter; LKH-3 (elkai) has a non-commercial licence and aborts on big
costs; PyVRP is not installed. The solver is one ``GtspSolver``: swapping it is one class.

OR-Tools works on integers: costs are scaled by ``scale = resolution / max cost`` and
rounded (integer costs, as in GTSPLIB, are used as they are). Each arc is off by at most
``0.5 / scale``, so the returned routes are within ``arcs / scale`` of the best the search
could find on the real costs; this bound is reported as ``rounding_error_bound``. The
reported cost is always recomputed from the real costs.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

from coordinator.errors import WatchmanError
from coordinator.watchman.gtsp import (
    GtspInstance,
    GtspSolution,
    Pairing,
    check_solution,
    route_cost,
    shortcut,
    shortcut_routes,
    single_vertex_tour,
)
from coordinator.watchman.milp import lp_lower_bound


@dataclass(frozen=True, slots=True, kw_only=True)
class RoutingSolver:
    """OR-Tools guided local search, portfolio of models and first-solution strategies.

    Attributes:
        time_limit_s: total search time (guided local search runs until this limit).
        resolution: integer cost of the longest arc after scaling.
        bound_fraction: share of the time limit spent on an LP lower bound (the root
            cutting-plane loop of the MILP) so that a gap can be reported; 0 skips it and
            reports no bound (gap 1).
    """

    time_limit_s: float = 2.0
    resolution: int = 1_000_000
    bound_fraction: float = 0.2

    def __post_init__(self) -> None:
        if not (math.isfinite(self.time_limit_s) and self.time_limit_s > 0):
            raise WatchmanError(
                f"time_limit_s must be a finite number > 0 (the heuristic searches until "
                f"its limit), got {self.time_limit_s}"
            )
        if not 0 <= self.bound_fraction < 1:
            raise WatchmanError(f"bound_fraction must be in [0, 1), got {self.bound_fraction}")
        if not 100 <= self.resolution <= 10**9:
            raise WatchmanError(f"resolution must be in [100, 1e9], got {self.resolution}")

    def solve(self, instance: GtspInstance) -> GtspSolution:
        """Best routes found within the time limit."""
        t0 = time.perf_counter()
        single = single_vertex_tour(instance)
        if single is not None:
            return _finish(instance, single, 0.0, t0)
        runs = [(model, first) for first in _FIRST for model in _MODELS]
        if instance.closed:
            runs = [(model, first) for model, first in runs if model == "copies"]
        bound = 0.0
        if self.bound_fraction > 0:
            bound = lp_lower_bound(instance, self.bound_fraction * self.time_limit_s)
        best: GtspSolution | None = None
        for k, (model, first) in enumerate(runs):
            search = _Routing(instance, self, model, first)
            left = self.time_limit_s - (time.perf_counter() - t0)
            search.time_limit_s = max(0.01, left / (len(runs) - k))
            try:
                sol = search.solve(t0)
            except WatchmanError:
                continue  # this run's slice of the time limit ended before a first solution
            if best is None or sol.cost < best.cost - 1e-9:
                best = sol
        if best is None:
            # On a loaded machine a tiny time limit can end every run before its first
            # solution; one more run with a floor of a second keeps the heuristic total.
            search = _Routing(instance, self, runs[0][0], runs[0][1])
            search.time_limit_s = max(1.0, self.time_limit_s)
            best = search.solve(t0)
        best = GtspSolution(
            routes=best.routes,
            finishes=best.finishes,
            cost=best.cost,
            lower_bound=min(bound, best.cost),
            rounding_error_bound=best.rounding_error_bound,
        )
        return _finish(instance, best, best.rounding_error_bound, t0)


def routing_solver(time_limit_s: float, size_hint: int) -> RoutingSolver:
    """The registry's ``"heuristic"``: the search runs to ``time_limit_s`` at any size."""
    return RoutingSolver(time_limit_s=time_limit_s)


_PCA = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
_PCI = routing_enums_pb2.FirstSolutionStrategy.PARALLEL_CHEAPEST_INSERTION
_FIRST = (_PCA, _PCI)
_MODELS = ("copies", "active")


def _finish(inst: GtspInstance, sol: GtspSolution, bound: float, t0: float) -> GtspSolution:
    return GtspSolution(
        routes=sol.routes,
        finishes=sol.finishes,
        cost=sol.cost,
        lower_bound=sol.lower_bound,
        proven_optimal=sol.proven_optimal,
        solve_time_s=time.perf_counter() - t0,
        rounding_error_bound=bound,
        solver="routing",
        nodes=inst.n,
    )


class _Routing:
    def __init__(self, inst: GtspInstance, cfg: RoutingSolver, model: str, first: int) -> None:
        self.inst, self.cfg, self.first = inst, cfg, first
        self.time_limit_s = cfg.time_limit_s
        n, m = inst.n, inst.m
        # Node list: vertices or copies (vertex, cluster), then depot nodes.
        self.active = model == "active" and not inst.closed
        if self.active:
            self.copy_vertex = list(range(n))
            self.copy_cluster = list(range(n))
        else:
            self.copy_vertex = [v for c in inst.clusters for v in c]
            self.copy_cluster = [k for k, c in enumerate(inst.clusters) for _ in c]
        nc = len(self.copy_vertex)
        self.nc = nc
        depots = inst.depots
        parts = [inst.distance]
        if depots is not None:
            parts += [depots.start, depots.finish, depots.direct]
        top = max(float(np.max(p)) for p in parts)
        self.scale = cfg.resolution / top if top > 0 else 1.0
        self.exact_costs = bool(np.all([np.all(p == np.round(p)) for p in parts]))
        self.exact_costs = self.exact_costs and top <= cfg.resolution
        if self.exact_costs:
            self.scale = 1.0  # integer costs (GTSPLIB) are used exactly
        self.free = not inst.closed and inst.pairing is Pairing.FREE and m > 1
        cv = np.asarray(self.copy_vertex)
        if depots is None:
            # Vehicles start and end at the vertices of the smallest cluster (see _closed).
            self.home = min(range(len(inst.clusters)), key=lambda k: len(inst.clusters[k]))
            keep = [i for i in range(nc) if self.copy_cluster[i] != self.home]
            self.nodes = [self.copy_vertex[i] for i in keep] + list(inst.clusters[self.home])
            idx = np.asarray(self.nodes)
            cost = inst.distance[np.ix_(idx, idx)]
            self.keep_clusters = [self.copy_cluster[i] for i in keep]
        else:
            size = nc + 2 * m + (1 if self.free else 0)
            cost = np.zeros((size, size))
            cost[:nc, :nc] = inst.distance[np.ix_(cv, cv)]
            cost[nc : nc + m, :nc] = depots.start[:, cv]
            cost[:nc, nc + m : nc + 2 * m] = depots.finish[cv, :]
            cost[nc : nc + m, nc + m : nc + 2 * m] = depots.direct
        self.cost = np.rint(cost * self.scale).astype(np.int64)
        if self.free:
            # Free pairing: the dummy end is reached only from a finish depot, and a finish
            # depot leads only to the dummy end. Forbidden arcs get a cost above any
            # feasible solution (not domain removals, which can starve the first-solution
            # heuristic), and the extraction checks none is used.
            self.forbidden = int(self.cost.max()) * (self.cost.shape[0] + 2) + 1
            end = self.cost.shape[0] - 1
            fin = slice(nc + m, nc + 2 * m)
            self.cost[: nc + m, end] = self.forbidden
            self.cost[fin, :] = self.forbidden
            self.cost[fin, end] = 0
        self.n_nodes = self.cost.shape[0]

    def solve(self, t0: float) -> GtspSolution:
        inst, m = self.inst, self.inst.m
        nc = self.nc
        if inst.closed:
            k = len(inst.clusters[self.home])
            homes = list(range(len(self.nodes) - k, len(self.nodes)))
            manager = pywrapcp.RoutingIndexManager(self.n_nodes, k, homes, homes)
        elif self.free:
            end = self.n_nodes - 1
            manager = pywrapcp.RoutingIndexManager(
                self.n_nodes, m, list(range(nc, nc + m)), [end] * m
            )
        else:
            manager = pywrapcp.RoutingIndexManager(
                self.n_nodes, m, list(range(nc, nc + m)), list(range(nc + m, nc + 2 * m))
            )
        routing = pywrapcp.RoutingModel(manager)
        transit = routing.RegisterTransitMatrix(self.cost.tolist())
        routing.SetArcCostEvaluatorOfAllVehicles(transit)
        clusters = self.keep_clusters if inst.closed else self.copy_cluster
        groups: dict[int, list[int]] = {}
        for node, k in enumerate(clusters):
            groups.setdefault(k, []).append(manager.NodeToIndex(node))
        if self.active:
            for node in range(nc):
                routing.AddDisjunction([manager.NodeToIndex(node)], 0)
            for c in inst.clusters:
                act = [routing.ActiveVar(manager.NodeToIndex(v)) for v in c]
                routing.solver().Add(routing.solver().Sum(act) >= 1)
        else:
            for members in groups.values():
                routing.AddDisjunction(members)  # no penalty: exactly one copy is mandatory
        if not inst.closed:
            # An empty route still travels from its start to its finish depot.
            for r in range(m):
                routing.SetVehicleUsedWhenEmpty(True, r)
        if inst.closed:
            # One tour: every extra vehicle used would cost more than any tour.
            routing.SetFixedCostOfAllVehicles(int(self.cost.sum()) + 1)
        params = pywrapcp.DefaultRoutingSearchParameters()
        params.first_solution_strategy = self.first
        params.local_search_metaheuristic = (
            routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
        )
        params.time_limit.FromMilliseconds(max(1, int(self.time_limit_s * 1000)))
        solution = routing.SolveWithParameters(params)
        if solution is None:
            raise WatchmanError("the routing search found no feasible routes")
        return self._extract(routing, manager, solution, t0)

    def _extract(
        self, routing: object, manager: object, solution: object, t0: float
    ) -> GtspSolution:
        inst, m, nc = self.inst, self.inst.m, self.nc
        rt: pywrapcp.RoutingModel = routing
        mg: pywrapcp.RoutingIndexManager = manager
        sol: pywrapcp.Assignment = solution
        raw: list[tuple[list[int], int]] = []
        for r in range(rt.vehicles()):
            idx = rt.Start(r)
            nodes = []
            while not rt.IsEnd(idx):
                nodes.append(mg.IndexToNode(idx))
                idx = sol.Value(rt.NextVar(idx))
            raw.append((nodes, mg.IndexToNode(idx)))
        if inst.closed:
            used = [(nodes, end) for nodes, end in raw if len(nodes) > 1]
            nodes = used[0][0] if used else raw[0][0]
            tour = shortcut([self.nodes[i] for i in nodes])
            routes: tuple[tuple[int, ...], ...] = (tour,)
            finishes: tuple[int, ...] = ()
        else:
            route_list, fin_list = [], []
            for r, (nodes, _end) in enumerate(raw):
                inner = [i for i in nodes[1:] if i < nc]
                fins = [i - nc - m for i in nodes if nc + m <= i < nc + 2 * m]
                if self.free and (len(fins) != 1 or nodes[-1] != nc + m + fins[0]):
                    raise WatchmanError("the routing search ended a robot at no finish depot")
                fin_list.append(fins[0] if self.free else r)
                route_list.append(tuple(self.copy_vertex[i] for i in inner))
            routes = shortcut_routes(route_list)
            finishes = tuple(fin_list)
        check_solution(inst, routes, finishes)
        cost = route_cost(inst, routes, finishes)
        arcs = sum(len(r) + 1 for r in routes)
        # Scale 1 alone does not mean exact: real costs whose maximum equals the resolution.
        bound = 0.0 if self.exact_costs else arcs / self.scale
        return _finish(inst, GtspSolution(routes=routes, finishes=finishes, cost=cost), bound, t0)
