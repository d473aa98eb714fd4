"""service (see DESIGN.md)."""
