"""Coordinator services: the planning libraries wired to the bus, one module per job."""

__all__: list[str] = []
