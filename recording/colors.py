"""One colour per vehicle, the same in pictures, recordings and the live view.

The colour is a function of the id alone (not of the order vehicles appear in), so a
vehicle keeps its colour in a live view that sees it join late and in a plot of the run.
The palette is Tableau 10 (matplotlib's ``tab10``, the ``matplotlib.colormaps['tab10']``
values), which is distinguishable for the common colour-vision deficiencies.
"""

from __future__ import annotations

import functools
import re
import zlib
from typing import Final

__all__ = ["PALETTE", "agent_color", "agent_color_hex"]

#: Tableau 10, as RGB in [0, 1].
PALETTE: Final[tuple[tuple[float, float, float], ...]] = tuple(
    (int(h[0:2], 16) / 255, int(h[2:4], 16) / 255, int(h[4:6], 16) / 255)
    for h in (
        "1f77b4",
        "ff7f0e",
        "2ca02c",
        "d62728",
        "9467bd",
        "8c564b",
        "e377c2",
        "7f7f7f",
        "bcbd22",
        "17becf",
    )
)
_NUMBERED: Final = re.compile(r"[A-Za-z_\-]*?(\d+)")


@functools.lru_cache(maxsize=1024)  # drawn with every pose: the ids of one fleet, few
def agent_color(agent_id: str) -> tuple[float, float, float]:
    """The vehicle's RGB colour: ``ugv1`` takes the first palette entry, ``ugv2`` the second...

    Ids that end in a number ``n`` take entry ``(n - 1) mod 10``; other ids a CRC-32 of the id.
    """
    match = _NUMBERED.fullmatch(agent_id)
    index = int(match.group(1)) - 1 if match else zlib.crc32(agent_id.encode())
    return PALETTE[index % len(PALETTE)]


def agent_color_hex(agent_id: str) -> str:
    """The vehicle's colour as ``#rrggbb`` (matplotlib and Foxglove layouts read it)."""
    r, g, b = agent_color(agent_id)
    return f"#{round(r * 255):02x}{round(g * 255):02x}{round(b * 255):02x}"
