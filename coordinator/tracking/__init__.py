"""Multi-robot multi-target tracking (SATA, thesis ch. 3): what a MAV team runs.

The problem model and its files (``model``, ``readers``, ``generator``); the solver family
(``solver``: the Protocol, one module per solver, ``registry.SOLVERS``); one dynamic step
(``estimation``: a Kalman filter per target, ``dynamic``: footprints, primitives and the
step's problem); and the local algorithm peer to peer (``views``, ``layered``, ``records``:
robot records on the codec and the per-robot decision).
"""

from coordinator.tracking.dynamic import (
    CircularFov,
    FieldOfView,
    PrimitiveSet,
    SquareFov,
    build_problem,
    chosen_ends,
)
from coordinator.tracking.errors import TrackingError, TrackingFileError
from coordinator.tracking.estimation import KalmanBank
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
from coordinator.tracking.registry import SOLVERS
from coordinator.tracking.solver import (
    SolverFactory,
    SolverOptions,
    TrackingSolution,
    TrackingSolver,
)
from coordinator.tracking.views import cut_view, merge_records, rounds_needed

__all__ = [
    "SOLVERS",
    "CircularFov",
    "FieldOfView",
    "KalmanBank",
    "LayeredDecider",
    "LocalDecision",
    "Primitive",
    "PrimitiveSet",
    "Robot",
    "SolverFactory",
    "SolverOptions",
    "SquareFov",
    "TrackingError",
    "TrackingFileError",
    "TrackingProblem",
    "TrackingSolution",
    "TrackingSolver",
    "bottleneck_value",
    "build_problem",
    "chosen_ends",
    "covered_targets",
    "cut_view",
    "decode_robot",
    "encode_robot",
    "fractional_bound",
    "load_problem",
    "local_decision",
    "merge_records",
    "rounds_needed",
    "run_local",
    "write_problem",
    "wta_objective",
]
