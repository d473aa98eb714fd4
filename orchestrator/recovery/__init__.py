"""recovery (see DESIGN.md)."""
