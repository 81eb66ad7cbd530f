"""The fingerprint of a world map, carried in the join handshake (``AgentStatus.world_id``).

A coordinator and an agent that loaded different maps (another world, another resolution,
an edited image) would exchange deltas that are either rejected (another grid) or, worse,
fused into a map of neither world (same grid, other walls). Each side hashes the map it
loaded; the coordinator refuses an agent whose fingerprint differs from its own.
"""

from __future__ import annotations

import hashlib
import json
from typing import Final

import numpy as np
import numpy.typing as npt

from gridmap.errors import MapMismatchError
from gridmap.occupancy import OccupancyMap
from protocol.grid import GridGeometry

#: Hex digits kept of the sha256 digest: 64 bits, far more than enough to tell maps apart.
FINGERPRINT_HEX: Final = 16


def grid_fingerprint(geometry: GridGeometry, cells: npt.NDArray[np.int8]) -> str:
    """The first :data:`FINGERPRINT_HEX` hex digits of sha256(geometry, cells).

    The geometry is hashed as canonical JSON (floats by ``repr``, so equal geometries give
    equal text), then the cells row-major as int8; ``cells`` may be any shape of the grid's
    size.

    Raises:
        MapMismatchError: ``cells`` is not of the grid's size.
    """
    flat = np.ascontiguousarray(cells, dtype=np.int8).reshape(-1)
    if flat.size != geometry.size:
        raise MapMismatchError(
            f"{flat.size} cells do not fill a {geometry.width} x {geometry.height} grid"
        )
    header = json.dumps(
        {
            "width": geometry.width,
            "height": geometry.height,
            "resolution_m": repr(float(geometry.resolution_m)),
            "origin_x_m": repr(float(geometry.origin_x_m)),
            "origin_y_m": repr(float(geometry.origin_y_m)),
            "frame": geometry.frame,
        },
        sort_keys=True,
    )
    digest = hashlib.sha256(header.encode())
    digest.update(flat.tobytes())
    return digest.hexdigest()[:FINGERPRINT_HEX]


def map_fingerprint(occupancy: OccupancyMap) -> str:
    """The fingerprint of a loaded map (see :func:`grid_fingerprint`)."""
    return grid_fingerprint(occupancy.geometry, occupancy.cells)
