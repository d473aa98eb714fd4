"""Deterministic discrete-event AMR fleet simulator (see DESIGN.md, "Simulator")."""
