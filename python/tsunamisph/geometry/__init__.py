"""Geometry: terrain surface and extruded buildings as triangle meshes, STL output, checks."""
