"""The tracking solver registry: the one name -> factory map of the solver family.

The CLI (``--algorithm`` choices of ``track-solve``, and of ``track`` through the
simulator's runner registry), the Fig. 3.4 experiment and the tests (every solver on the
same problems) all read :data:`SOLVERS`; adding a solver is one module with a
:class:`~coordinator.tracking.solver.TrackingSolver` and one entry here.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Final

from coordinator.tracking.bottleneck import lp_solver
from coordinator.tracking.greedy import greedy_solver
from coordinator.tracking.local import local_solver
from coordinator.tracking.milp import optimal_solver
from coordinator.tracking.random_choice import random_solver
from coordinator.tracking.solver import SolverFactory

__all__ = ["SOLVERS"]

#: Every tracking solver by name. ``optimal``: WINNERTAKESALL (Eq. 3.1-3.2) by MILP;
#: ``local``: the h-layer local algorithm of Sung et al.; ``greedy``: Tokekar et al.'s
#: 1/2-approximation; ``random``: a uniform primitive per robot; ``lp``: the BOTTLENECK
#: max-min LP optimum, rounded.
SOLVERS: Final[Mapping[str, SolverFactory]] = MappingProxyType(
    {
        "optimal": optimal_solver,
        "local": local_solver,
        "greedy": greedy_solver,
        "random": random_solver,
        "lp": lp_solver,
    }
)
