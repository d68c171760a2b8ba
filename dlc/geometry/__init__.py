"""Geometry helpers: SE(3), neighbour search, normals, curvature, voxels."""
