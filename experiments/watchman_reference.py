"""The thesis's published numbers that the watchman experiment is compared with.

Budhiraja 2017, §2.5. Table 2.1 gives solve times of one "representative problem"
(``|V| = 20, |X| = 10``) by reduction and solver. Fig. 2.3 is plotted only: the text gives
no numbers for it, so there is nothing to tabulate. Where the thesis has no counterpart of
one of our methods the reference value is NaN, never 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "THESIS_COUNTERPART",
    "THESIS_TABLE_2_1",
    "ThesisTiming",
    "counterpart_label",
    "counterpart_time_s",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class ThesisTiming:
    """One row of thesis Table 2.1.

    Attributes:
        reduction: the GTSP-to-TSP reduction (``"-"``: the GTSP solved directly).
        solver: the solver used.
        viewpoints: ``|V|`` of the instance.
        targets: ``|X|`` of the instance.
        time_s: the reported solve time.
    """

    reduction: str
    solver: str
    viewpoints: int
    targets: int
    time_s: float

    @property
    def label(self) -> str:
        """``"reduction + solver"``, or the solver alone for a direct solve."""
        return self.solver if self.reduction == "-" else f"{self.reduction} + {self.solver}"


#: Thesis Table 2.1 (|V| = 20, |X| = 10), in the thesis's order.
THESIS_TABLE_2_1: tuple[ThesisTiming, ...] = (
    ThesisTiming(
        reduction="Lien-Ma", solver="Concorde (DFS)", viewpoints=20, targets=10, time_s=159.97
    ),
    ThesisTiming(
        reduction="Lien-Ma", solver="Concorde (BFS)", viewpoints=20, targets=10, time_s=225.0
    ),
    ThesisTiming(reduction="-", solver="MATLAB ILP", viewpoints=20, targets=10, time_s=40.0),
    ThesisTiming(
        reduction="Noon-Bean", solver="Concorde (BFS)", viewpoints=20, targets=10, time_s=2.7
    ),
)

_MATLAB_ILP, _NOON_BEAN_CONCORDE = THESIS_TABLE_2_1[2], THESIS_TABLE_2_1[3]

#: The thesis row each of our methods corresponds to (same reduction, other solver; the
#: MILP for a direct exact solve); ``None``: the thesis has no counterpart.
THESIS_COUNTERPART: dict[str, ThesisTiming | None] = {
    "exact-milp": _MATLAB_ILP,
    "ortools": None,
    "noon-bean+milp": _NOON_BEAN_CONCORDE,
    "noon-bean+ortools": _NOON_BEAN_CONCORDE,
}


def counterpart_label(method: str) -> str:
    """The thesis row of ``method`` with its time, e.g. ``"MATLAB ILP (40 s)"``; ``"-"``."""
    row = THESIS_COUNTERPART.get(method)
    return "-" if row is None else f"{row.label} ({row.time_s:g} s)"


def counterpart_time_s(method: str) -> float:
    """The thesis's time for ``method``'s counterpart; NaN where the thesis has none."""
    row = THESIS_COUNTERPART.get(method)
    return math.nan if row is None else row.time_s
