"""Console-script entry points: parse, configure, call the library, write (DESIGN.md "cli/")."""

__all__: list[str] = []
