"""Multi-robot multi-target tracking (SATA, thesis ch. 3): model, readers and solvers."""

from coordinator.tracking.errors import TrackingError, TrackingFileError
from coordinator.tracking.layered import LocalDecision, fractional_bound, local_decision
from coordinator.tracking.local import bottleneck_value, run_local
from coordinator.tracking.model import (
    Primitive,
    Robot,
    TrackingProblem,
    covered_targets,
    wta_objective,
)
from coordinator.tracking.readers import load_problem, write_problem
from coordinator.tracking.records import LayeredDecider, decode_robot, encode_robot
from coordinator.tracking.registry import SOLVERS, make_solver
from coordinator.tracking.solver import (
    SolverFactory,
    SolverOptions,
    TrackingSolution,
    TrackingSolver,
)
from coordinator.tracking.views import cut_view, merge_records, rounds_needed

__all__ = [
    "SOLVERS",
    "LayeredDecider",
    "LocalDecision",
    "Primitive",
    "Robot",
    "SolverFactory",
    "SolverOptions",
    "TrackingError",
    "TrackingFileError",
    "TrackingProblem",
    "TrackingSolution",
    "TrackingSolver",
    "bottleneck_value",
    "covered_targets",
    "cut_view",
    "decode_robot",
    "encode_robot",
    "fractional_bound",
    "load_problem",
    "local_decision",
    "make_solver",
    "merge_records",
    "rounds_needed",
    "run_local",
    "write_problem",
    "wta_objective",
]
