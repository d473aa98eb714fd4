"""planning (see DESIGN.md)."""
