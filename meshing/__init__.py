"""Implicit shapes, tetrahedral bands around level sets, marching tetrahedra and mesh I/O.

Public API: :mod:`meshing.shapes` (``sphere``, ``torus``, ``genus2``, ``wireframe``,
``mesh_sdf``, ``from_grid``, ``offset``, ``smooth_union``), :func:`tet_band`,
:func:`band_from_arrays`, :class:`Band`, :func:`marching_tets`, :class:`LevelSetMesh`, and
:mod:`meshing.io` (``read_mesh``, ``write_mesh``) and :func:`meshing.repair.repair_mesh`
(defective meshes made manifold and oriented, holes optionally filled).
"""

from meshing import io, repair, shapes
from meshing.band import Band, band_from_arrays, tet_band
from meshing.marching import LevelSetMesh, marching_tets
from meshing.shapes import Shape

__all__ = [
    "Band",
    "LevelSetMesh",
    "Shape",
    "band_from_arrays",
    "io",
    "marching_tets",
    "repair",
    "shapes",
    "tet_band",
]
