"""Multi-robot watchman routes for inspection (Budhiraja 2017, ch. 2).

Typical use::

    problem = load_problem(path)                      # or InspectionProblem(...)
    plan = plan_inspection(problem, robots=3, mode=DepotMode.INTERCHANGEABLE,
                           solver=make_solver("exact", time_limit_s=60))
    plan.tours   # viewpoint ids per robot
    plan.paths   # (x, y) polylines per robot, depot to depot, around obstacles

Pieces: ``reduce_to_gtsp`` (visibility graph, metric completion, clusters), the solver
family behind the ``GtspSolver`` protocol (module ``solver``), one module per solver
(``exact``: ``ExactSolver`` over ``MilpSolver`` and ``SymmetricGtspSolver``; ``routing``:
``RoutingSolver``; ``pyvrp_solver``: ``PyVrpSolver`` and the registry's ``HeuristicSolver``;
``noon_bean_solver``: ``NoonBeanSolver``; ``brute``:
``BruteForceSolver``) and their registry ``SOLVERS`` (name -> factory, read by
``make_solver``), the Noon–Bean reduction to an ATSP (``build_atsp``/``decode_tour``) and the
GTSPLIB reader (``read_gtsplib``).
"""

from coordinator.watchman.brute import BruteForceSolver, brute_force_gtsp, held_karp_atsp
from coordinator.watchman.environment import (
    Environment,
    GridEnvironment,
    PolygonEnvironment,
    grid_viewpoints,
)
from coordinator.watchman.exact import ExactSolver
from coordinator.watchman.generate import random_problem
from coordinator.watchman.gtsp import (
    DepotCosts,
    GtspInstance,
    GtspSolution,
    Pairing,
    check_solution,
    route_cost,
)
from coordinator.watchman.gtsp_local import GtspLocalSearch
from coordinator.watchman.gtsplib import GtspLibInstance, read_gtsplib
from coordinator.watchman.metric import WatchmanGtsp, reduce_to_gtsp
from coordinator.watchman.milp import MilpSolver
from coordinator.watchman.noon_bean import AtspReduction, build_atsp, decode_tour
from coordinator.watchman.noon_bean_solver import ATSP_SCALE, NoonBeanSolver
from coordinator.watchman.plan import WatchmanPlan, plan_inspection
from coordinator.watchman.problem import Camera, DepotMode, InspectionProblem, Viewpoint
from coordinator.watchman.problem_file import load_problem, parse_problem
from coordinator.watchman.pyvrp_solver import HeuristicSolver, PyVrpSolver
from coordinator.watchman.registry import SOLVERS, make_solver
from coordinator.watchman.routing import RoutingSolver
from coordinator.watchman.solver import GtspSolver, SolverFactory

__all__ = [
    "ATSP_SCALE",
    "SOLVERS",
    "AtspReduction",
    "BruteForceSolver",
    "Camera",
    "DepotCosts",
    "DepotMode",
    "Environment",
    "ExactSolver",
    "GridEnvironment",
    "GtspInstance",
    "GtspLibInstance",
    "GtspLocalSearch",
    "GtspSolution",
    "GtspSolver",
    "HeuristicSolver",
    "InspectionProblem",
    "MilpSolver",
    "NoonBeanSolver",
    "Pairing",
    "PolygonEnvironment",
    "PyVrpSolver",
    "RoutingSolver",
    "SolverFactory",
    "Viewpoint",
    "WatchmanGtsp",
    "WatchmanPlan",
    "brute_force_gtsp",
    "build_atsp",
    "check_solution",
    "decode_tour",
    "grid_viewpoints",
    "held_karp_atsp",
    "load_problem",
    "make_solver",
    "parse_problem",
    "plan_inspection",
    "random_problem",
    "read_gtsplib",
    "reduce_to_gtsp",
    "route_cost",
]
