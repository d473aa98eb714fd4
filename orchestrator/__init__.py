"""amrorch: event-sourced orchestration of autonomous mobile robot fleets.

The package is split by concept (see DESIGN.md): `events` and `store` hold the
durable log; `bt`, `planning`, `knowledge` and `recovery` are the decision
core; `service` and `cli` are the imperative shell.
"""

__version__ = "0.1.0"
