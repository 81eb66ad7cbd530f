"""Sweeps that reproduce and extend the papers' figures: runs, tables, plots, reference values."""

__all__: list[str] = []
