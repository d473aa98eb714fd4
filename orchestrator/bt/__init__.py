"""bt (see DESIGN.md)."""
