"""File formats: USD output (and, later, glTF / USD / meshio input)."""
