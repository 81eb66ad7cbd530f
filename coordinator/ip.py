"""The ``ip`` allocator: the 0-1 integer program of Dewan et al. 2013 §III-C (Eq. 6–8).

Two backends build the same program: ``"matrix"`` (:mod:`coordinator.ip_matrix`, sparse
matrix straight into HiGHS, the default) and ``"cvxpy"`` (:mod:`coordinator.ip_model`, the
source of truth, imported only when chosen because cvxpy takes about a second to import).
Without MAVs the program is the homogeneous Eq. 1.
"""

from __future__ import annotations

import math

from coordinator.allocation_outcome import Allocation
from coordinator.allocation_problem import AllocationError, AllocationProblem
from coordinator.ip_matrix import solve_matrix

__all__ = ["IP_BACKENDS", "IpAllocator"]

IP_BACKENDS = ("matrix", "cvxpy")


class IpAllocator:
    """Optimal allotment of goals to UGVs and MAVs under Eq. 7–8 (HiGHS branch and cut).

    Args:
        backend: ``"matrix"`` (fast) or ``"cvxpy"`` (reference model).
        visibility: impose Eq. 7; False gives the relaxed program ("constraints off").
        separation: impose the minimum distance C between allotted goals.
        time_limit_s: HiGHS time limit; on expiry the best allotment found is returned.
        mip_rel_gap: HiGHS relative optimality gap (the default asks for the optimum).
    """

    name = "ip"

    def __init__(
        self,
        *,
        backend: str = "matrix",
        visibility: bool = True,
        separation: bool = True,
        time_limit_s: float = 10.0,
        mip_rel_gap: float = 1e-9,
    ) -> None:
        if backend not in IP_BACKENDS:
            raise AllocationError(f"backend must be one of {IP_BACKENDS}, got {backend!r}")
        if not (math.isfinite(time_limit_s) and time_limit_s > 0):
            raise AllocationError(f"time_limit_s must be a finite number > 0, got {time_limit_s}")
        if not (math.isfinite(mip_rel_gap) and mip_rel_gap >= 0):
            raise AllocationError(f"mip_rel_gap must be a finite number >= 0, got {mip_rel_gap}")
        self.backend = backend
        self.visibility = visibility
        self.separation = separation
        self.time_limit_s = time_limit_s
        self.mip_rel_gap = mip_rel_gap

    def allocate(self, problem: AllocationProblem) -> Allocation:
        """Solve Eq. 6–8 for ``problem``; build and solve times are on the result."""
        if self.backend == "cvxpy":
            from coordinator.ip_model import solve_cvxpy

            solve = solve_cvxpy
        else:
            solve = solve_matrix
        return solve(
            problem,
            visibility=self.visibility,
            separation=self.separation,
            time_limit_s=self.time_limit_s,
            mip_rel_gap=self.mip_rel_gap,
        )
