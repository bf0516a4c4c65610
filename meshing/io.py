"""Mesh files in and out, through libigl (triangle meshes) and meshio (tet and VTK meshes).

Formats: triangle meshes ``.obj .off .ply .stl`` (libigl; STL facets come unmerged and are
welded by exact coordinate equality), tet or triangle meshes ``.vtu .vtk .msh .mesh`` (meshio).
Every reader returns fresh ``(V, S)`` arrays: ``V`` float64 (n, 3), ``S`` int64 (m, 3) triangles
or (m, 4) tets (when a file holds both, the tets). Unreferenced vertices are kept in ``V`` (the
complex built from ``S`` ignores them); :func:`read_mesh` reports their number in its
``info`` dict.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["MeshReadError", "read_mesh", "write_mesh"]

TRIANGLE_FORMATS = (".obj", ".off", ".ply", ".stl")
MESHIO_FORMATS = (".vtu", ".vtk", ".msh", ".mesh")


class MeshReadError(ValueError):
    """A file could not be read as a mesh (missing, unknown format, empty, malformed)."""


def _weld(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices with identical coordinates (STL stores three per facet)."""
    uniq, inv = np.unique(V, axis=0, return_inverse=True)
    return uniq, inv.reshape(-1)[F]


def read_mesh(path) -> tuple[np.ndarray, np.ndarray, dict]:
    """Read a triangle or tet mesh file.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    V : (n, 3) float64
    S : (m, 3) or (m, 4) int64
    info : dict
        ``format``, ``unreferenced_vertices``.

    Raises
    ------
    MeshReadError
        Missing file, unsupported extension, unreadable content, no triangles or tets,
        indices out of range, NaN/inf coordinates.
    """
    path = Path(path)
    if not path.is_file():
        raise MeshReadError(f"{path}: no such file")
    ext = path.suffix.lower()
    try:
        if ext in TRIANGLE_FORMATS:
            import igl

            V, F = igl.read_triangle_mesh(os.fspath(path))
            V = np.asarray(V, dtype=np.float64)
            S = np.asarray(F, dtype=np.int64)
            if ext == ".stl" and len(S):
                V, S = _weld(V, S)
        elif ext in MESHIO_FORMATS:
            import meshio

            m = meshio.read(os.fspath(path))
            V = np.asarray(m.points, dtype=np.float64)
            if V.ndim == 2 and V.shape[1] == 2:
                V = np.hstack([V, np.zeros((len(V), 1))])
            blocks = {}
            for cb in m.cells:
                blocks.setdefault(cb.type, []).append(np.asarray(cb.data))
            if "tetra" in blocks:
                S = np.vstack(blocks["tetra"])
            elif "triangle" in blocks:
                S = np.vstack(blocks["triangle"])
            else:
                raise MeshReadError(f"{path}: no triangle or tetra cells "
                                    f"(found {sorted(blocks) or 'none'})")
            S = S.astype(np.int64)
        else:
            raise MeshReadError(f"{path}: unsupported extension {ext!r}; use one of "
                                f"{', '.join(TRIANGLE_FORMATS + MESHIO_FORMATS)}")
    except MeshReadError:
        raise
    except Exception as exc:  # a library's own parse error: report it in one line
        raise MeshReadError(f"{path}: could not read as a mesh ({type(exc).__name__}: "
                            f"{str(exc).strip().splitlines()[0] if str(exc).strip() else ''})"
                            ) from exc
    if V.ndim != 2 or V.shape[1] != 3 or len(S) == 0 or S.ndim != 2:
        raise MeshReadError(f"{path}: empty mesh or not a 3D triangle/tet mesh "
                            f"(vertices {V.shape}, cells {S.shape})")
    if not np.isfinite(V).all():
        raise MeshReadError(f"{path}: vertex coordinates contain NaN or inf")
    if S.min() < 0 or S.max() >= len(V):
        raise MeshReadError(f"{path}: cell indices out of range [0, {len(V)})")
    used = np.zeros(len(V), dtype=bool)
    used[S.ravel()] = True
    return V, S, {"format": ext, "unreferenced_vertices": int((~used).sum())}


def write_mesh(path, V, S, *, cell_data: dict | None = None) -> None:
    """Write a triangle or tet mesh (and optional per-cell arrays) with meshio or libigl.

    ``.vtu`` keeps ``cell_data`` (name -> (m,) or (m, 3) arrays) for ParaView.
    """
    path = Path(path)
    V = np.asarray(V, dtype=np.float64)
    S = np.asarray(S, dtype=np.int64)
    ext = path.suffix.lower()
    if ext in TRIANGLE_FORMATS and S.shape[1] == 3 and not cell_data:
        import igl

        igl.write_triangle_mesh(os.fspath(path), V, S)
        return
    if ext not in MESHIO_FORMATS:
        raise ValueError(f"cannot write {ext!r} with cell data or tets; use .vtu")
    import meshio

    kind = {3: "triangle", 4: "tetra"}[S.shape[1]]
    data = {k: [np.asarray(v)] for k, v in (cell_data or {}).items()}
    meshio.write(os.fspath(path), meshio.Mesh(V, [(kind, S)], cell_data=data))
