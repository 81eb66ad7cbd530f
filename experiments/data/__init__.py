"""Data the experiments need, shipped inside the package so an installed tandem runs them.

``sata/``: the SATA multi-target tracking benchmark and the authors' results (its SOURCES.md
says where they come from). ``gtsplib/``: GTSPLIB instances with their best known values
(``tandem-sim experiment gtsplib``'s default folder; SOURCES.md there).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["GTSPLIB_DATA", "SATA_DATA"]

#: The authors' benchmark folder (holding ``t50/`` and ``t50_results.csv``).
SATA_DATA = Path(__file__).resolve().parent / "sata"
#: GTSPLIB instances and ``values.csv`` (the same files as ``tests/data/gtsp``).
GTSPLIB_DATA = Path(__file__).resolve().parent / "gtsplib"
