"""Map deltas: the cells one sender observed, ordered per sender (DESIGN.md "Map sharing")."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Final, Literal

import numpy as np
import numpy.typing as npt

from protocol.errors import FieldError, OversizedError
from protocol.grid import CELL_VALUES, GridGeometry
from protocol.messages._checks import check_id, finite, member, same_fields

Layer = Literal["floor", "elevated"]
LAYERS: Final = ("floor", "elevated")

#: The elevated layer's fourth value, between "seen: no surface" (0) and "surface mapped from
#: above" (100): a MAV's sonar found an elevated surface there that no down-facing sensor has
#: mapped yet (Dewan et al. 2013 §III-B: what passive MAV frontiers are made of). The order
#: UNKNOWN < NO_SURFACE < DETECTED < SURFACE keeps the cell-wise ``max`` join: a detected cell
#: becomes SURFACE once mapped; truthful sensors never call a detected cell NO_SURFACE.
DETECTED: Final = 50

#: Largest map delta accepted: a 4000 x 4000 grid, i.e. a 200 m square at 0.05 m.
MAX_DELTA_CELLS: Final = 16_000_000


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class MapDelta:
    """Cells one sender observed, as sorted flat indices into ``geometry`` with values.

    ``seq`` counts the sender's deltas from 0 within one ``epoch`` (one process lifetime);
    a ``snapshot`` carries the sender's whole map up to and including ``seq``.
    """

    agent_id: str
    epoch: int
    seq: int
    layer: Layer
    geometry: GridGeometry
    indices: npt.NDArray[np.uint32]
    values: npt.NDArray[np.int8]
    stamp_s: float = 0.0
    snapshot: bool = False

    ARRAY_DTYPES: ClassVar[dict[str, str]] = {"indices": "<u4", "values": "i1"}

    def __post_init__(self) -> None:
        check_id(self.agent_id)
        if self.epoch < 0 or self.seq < 0:
            raise FieldError(f"epoch and seq must be >= 0, got {self.epoch}, {self.seq}")
        member("layer", self.layer, LAYERS)
        finite("stamp_s", self.stamp_s)
        idx, val = self.indices, self.values
        if idx.ndim != 1 or val.ndim != 1 or idx.shape != val.shape:
            raise FieldError(
                f"indices and values must be 1-D of equal length, got {idx.shape} and {val.shape}"
            )
        if idx.dtype != np.uint32 or val.dtype != np.int8:
            raise FieldError(
                f"indices must be uint32 and values int8, got {idx.dtype}, {val.dtype}"
            )
        if idx.size > MAX_DELTA_CELLS:
            raise OversizedError(f"a delta holds at most {MAX_DELTA_CELLS} cells, got {idx.size}")
        if idx.size == 0:
            return
        if idx.size > 1 and not bool(np.all(idx[1:] > idx[:-1])):
            raise FieldError("indices must be strictly increasing (sorted, no duplicates)")
        if int(idx[-1]) >= self.geometry.size:
            raise FieldError(
                f"cell index {int(idx[-1])} is off the {self.geometry.width} x "
                f"{self.geometry.height} grid"
            )
        ok = (val == CELL_VALUES[0]) | (val == CELL_VALUES[1]) | (val == CELL_VALUES[2])
        if self.layer == "elevated":
            ok |= val == DETECTED
        if not bool(ok.all()):
            bad = int(val[~ok][0])
            allowed = "-1, 0, 50 or 100" if self.layer == "elevated" else "-1, 0 or 100"
            raise FieldError(f"{self.layer} cell values must be {allowed}, got {bad}")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MapDelta):
            return NotImplemented
        return same_fields(self, other, _SCALARS, ("indices", "values"))

    __hash__ = None  # type: ignore[assignment]  # holds arrays: not hashable


_SCALARS: Final = ("agent_id", "epoch", "seq", "layer", "geometry", "stamp_s", "snapshot")
