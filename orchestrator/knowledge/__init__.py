"""knowledge (see DESIGN.md)."""
