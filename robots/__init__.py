"""Registry data: robots/registry.json maps short names to example-robot-data URDFs; robots/urdf/ holds extra test URDFs."""
