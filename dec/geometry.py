r"""Geometry of triangles and tetrahedra, vectorised over a mesh (numpy only).

The one home of the formulas that the operators, the marching tetrahedra, the band builder
and the test meshes share. Every function takes vertex coordinates ``V`` ``(n, 3)`` and a
simplex array (``F`` ``(m, 3)`` triangles or ``T`` ``(k, 4)`` tetrahedra, integer indices
into ``V``) and returns one row per simplex; a triangle ``F[t] = (a, b, c)`` or a tet
``T[t] = (a, b, c, d)`` names the points :math:`a, b, c, d` of its rows of ``V``.

* :func:`triangle_double_normals`: :math:`(b - a) \times (c - a)` (length twice the area);
* :func:`triangle_areas`: :math:`|(b - a) \times (c - a)| / 2`;
* :func:`triangle_normals`: the unit normal, with a choice for zero-area faces;
* :func:`tet_signed_volumes`: :math:`(b - a) \cdot ((c - a) \times (d - a)) / 6`;
* :func:`enclosed_volume`: the signed volume inside a closed oriented triangle mesh;
* :func:`triangle_p1_gradients`, :func:`tet_p1_gradients`: gradients of the barycentric
  coordinates (the P1 hat functions); :func:`tet_interpolant_gradients`: the gradient of the
  P1 interpolant of vertex values in each tet;
* :func:`tangent_frames`: an orthonormal basis of the plane normal to each unit vector.

Bad shapes, dtypes or out-of-range indices raise ``ValueError``. Degenerate simplices are not
detected here (that needs a scale, which the caller knows): each function says what comes out
for them. The module constants are the shared tolerance literals of the library.
"""

from __future__ import annotations

import numpy as np

from dec._validate import _require_real

__all__ = [
    "ROUNDOFF_RTOL",
    "TINY",
    "VANISH_RTOL",
    "enclosed_volume",
    "power_of_two_unit",
    "tangent_frames",
    "tet_interpolant_gradients",
    "tet_p1_gradients",
    "tet_signed_volumes",
    "triangle_areas",
    "triangle_double_normals",
    "triangle_normals",
    "triangle_p1_gradients",
]

TINY = 1e-300
"""Floor of a norm or scale before dividing by it (``x / max(|x|, TINY)``): keeps ``0 / 0``
out of a result without changing any non-zero quantity of a real mesh."""

VANISH_RTOL = 1e-12
"""A non-negative quantity *vanishes* when it is ``<= VANISH_RTOL`` times its reference scale
(the largest value of its kind, or the size of the coordinates): a gradient that is zero in a
tet, a flat or inverted element, a point lying on a surface. Far above round-off (1e-16), far
below any real feature."""

ROUNDOFF_RTOL = 1e-14
"""A quantity is *zero to round-off* when it is ``<= ROUNDOFF_RTOL`` times the scale of the
numbers it was computed from (a few ulps times the number of operations): a flat tetrahedron
of a user's mesh, a level-set function constant on a face."""

_FRAME_SWITCH = 0.9
""":func:`tangent_frames` crosses ``n`` with ``e_x`` when ``|n_x| < 0.9``, else with ``e_y``,
so the crossed pair is never close to parallel (``|n x a| >= sqrt(1 - 0.81) = 0.44``)."""


# --------------------------------------------------------------------------- input checks


def _rows3(a, name: str, rows: str = "n") -> np.ndarray:
    """A real ``(rows, 3)`` array as float64 (coordinates or vectors; NaN passes through)."""
    arr = np.asarray(a)
    _require_real(arr, name)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape ({rows}, 3), got {arr.shape}")
    return np.asarray(arr, dtype=np.float64)


def _simplices(S, name: str, width: int, n: int) -> np.ndarray:
    arr = np.asarray(S)
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"{name} must have shape (m, {width}), got {arr.shape}")
    if arr.size == 0:
        return arr.astype(np.intp)
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must be an integer array, got dtype {arr.dtype}")
    lo, hi = int(arr.min()), int(arr.max())
    if lo < 0 or hi >= n:
        raise ValueError(f"{name} has an index outside [0, {n}) (min {lo}, max {hi}); V has "
                         f"{n} rows")
    return arr


def _mesh(V, S, name: str, width: int) -> tuple[np.ndarray, np.ndarray]:
    Vc = _rows3(V, "V")
    return Vc, _simplices(S, name, width, len(Vc))


def _unit_vectors(a, name: str) -> np.ndarray:
    return _rows3(a, name, "k")


# --------------------------------------------------------------------------- triangles


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of two ``(m, 3)`` arrays, the same products in the same order (so the same
    bits), without its axis handling: 3x faster at 1e6 rows."""
    out = np.empty_like(a)
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    np.subtract(a1 * b2, a2 * b1, out=out[:, 0])
    np.subtract(a2 * b0, a0 * b2, out=out[:, 1])
    np.subtract(a0 * b1, a1 * b0, out=out[:, 2])
    return out


def triangle_double_normals(V, F) -> np.ndarray:
    r"""Unnormalised normals :math:`(b - a) \times (c - a)` of the triangles, ``(m, 3)``.

    Length :math:`2 |t|` (twice the area), direction given by the orientation ``(a, b, c)``
    (right-hand rule); zero for a zero-area triangle.
    """
    Vc, Fc = _mesh(V, F, "F", 3)
    a = Vc[Fc[:, 0]]
    return _cross(Vc[Fc[:, 1]] - a, Vc[Fc[:, 2]] - a)


def triangle_areas(V, F) -> np.ndarray:
    r"""Areas :math:`|t| = \tfrac12 |(b - a) \times (c - a)|` of the triangles, ``(m,)``
    (0 for a degenerate triangle)."""
    return 0.5 * np.linalg.norm(triangle_double_normals(V, F), axis=1)


def triangle_normals(V, F, *, degenerate: str = "nan") -> np.ndarray:
    r"""Unit normals :math:`n_t = (b - a) \times (c - a) / |(b - a) \times (c - a)|`, ``(m, 3)``.

    Parameters
    ----------
    V : (n, 3) float array
    F : (m, 3) int array
    degenerate : {"nan", "zero"}
        What a zero-area triangle (zero cross product) gets. ``"nan"`` (default): the plain
        quotient, a row of NaN (numpy warns about the invalid division); for callers that
        have refused degenerate faces before, as :func:`hodge.operators.face_normals`.
        ``"zero"``: the quotient by :math:`\max(|\cdot|, \mathrm{TINY})`, a zero row (other
        rows unchanged); for pictures and diagnostics that must not fail.

    Raises
    ------
    ValueError
        Bad shapes or dtypes, indices out of range, or an unknown ``degenerate``.
    """
    if degenerate not in ("nan", "zero"):
        raise ValueError(f"degenerate must be 'nan' or 'zero', got {degenerate!r}")
    n = triangle_double_normals(V, F)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    if degenerate == "zero":
        norm = np.maximum(norm, TINY)
    return n / norm


def triangle_p1_gradients(V, F, *, normals: np.ndarray | None = None,
                          twice_areas: np.ndarray | None = None) -> np.ndarray:
    r"""Gradients of the barycentric coordinates (P1 hat functions) of the triangles,
    ``(m, 3, 3)``: ``[t, i]`` is :math:`\nabla\lambda_i` of corner ``F[t, i]`` in face ``t``.

    For the oriented face ``(i, j, k)``, :math:`\nabla\lambda_i = n_t \times (p_k - p_j) /
    (2 |t|)`, with :math:`n_t` the unit normal: the altitude vector :math:`h` from edge
    ``jk`` to vertex ``i`` divided by :math:`|h|^2` (tangent to the face, independent of the
    orientation). The three gradients sum to zero and
    :math:`\sum_i f(p_i) \nabla\lambda_i = \nabla f` for every linear ``f``. A zero-area face
    gives NaN/inf rows (numpy warns). ``normals`` (unit, ``(m, 3)``) and ``twice_areas``
    (``(m,)``), when the caller has them (:func:`triangle_double_normals`), are used instead
    of a second cross product.
    """
    Vc, Fc = _mesh(V, F, "F", 3)
    p = [Vc[Fc[:, i]] for i in range(3)]                        # corners, gathered once
    if normals is None or twice_areas is None:
        d = _cross(p[1] - p[0], p[2] - p[0])
        twice_area = np.linalg.norm(d, axis=1, keepdims=True)   # 2 |t|
        n = d / twice_area
    else:
        n = normals
        twice_area = np.asarray(twice_areas, dtype=np.float64).reshape(-1, 1)
    out = np.empty((len(Fc), 3, 3))
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        out[:, i] = _cross(n, p[k] - p[j]) / twice_area
    return out


def enclosed_volume(V, F) -> float:
    r"""Signed volume enclosed by a closed oriented triangle mesh,
    :math:`\tfrac16 \sum_t a \cdot (b \times c)` (divergence theorem: the sum of the signed
    volumes of the tets joining the origin to the faces).

    Positive when the normals :math:`(b - a) \times (c - a)` point outwards; meaningless for
    an open mesh (it then depends on the origin).
    """
    Vc, Fc = _mesh(V, F, "F", 3)
    apex = np.vstack([Vc, np.zeros((1, 3))])
    cones = np.concatenate([np.full((len(Fc), 1), len(Vc), dtype=np.intp), Fc], axis=1)
    return float(tet_signed_volumes(apex, cones).sum())


# --------------------------------------------------------------------------- tetrahedra


def tet_signed_volumes(V, T) -> np.ndarray:
    r"""Signed volumes :math:`(b - a) \cdot ((c - a) \times (d - a)) / 6
    = \det[b - a, c - a, d - a] / 6` of the tets, ``(k,)``.

    Positive for a positively oriented tet, and the sign flips when two vertices are swapped;
    0 (to round-off) for a flat tet.
    """
    Vc, Tc = _mesh(V, T, "T", 4)
    a = Vc[Tc[:, 0]]
    return np.einsum("ij,ij->i", Vc[Tc[:, 1]] - a,
                     np.cross(Vc[Tc[:, 2]] - a, Vc[Tc[:, 3]] - a)) / 6.0


def tet_p1_gradients(V, T) -> np.ndarray:
    r"""Gradients of the barycentric coordinates (P1 hat functions) of the tets, ``(k, 4, 3)``:
    ``[t, i]`` is :math:`\nabla\lambda_i` of corner ``T[t, i]`` in tet ``t``.

    :math:`\nabla\lambda_i = \nu_i / (6 v_t)`, the inward area normal of the face opposite
    corner ``i`` over six times the signed volume (independent of the orientation); computed
    as the rows of :math:`E^{-T}`, :math:`E = [b - a, c - a, d - a]` (rows), for
    :math:`\lambda_1, \lambda_2, \lambda_3`, and :math:`\nabla\lambda_0 = -\sum_{i \ge 1}
    \nabla\lambda_i`. The four sum to zero and :math:`\sum_i f(p_i) \nabla\lambda_i = \nabla f`
    for every linear ``f``.

    Raises
    ------
    ValueError
        Bad shapes or dtypes, indices out of range.
    numpy.linalg.LinAlgError
        A tet is exactly flat (its edge matrix is singular).
    """
    Vc, Tc = _mesh(V, T, "T", 4)
    a = Vc[Tc[:, 0]]
    E = np.stack([Vc[Tc[:, 1]] - a, Vc[Tc[:, 2]] - a, Vc[Tc[:, 3]] - a],
                 axis=1)                                   # (k, 3 edges, 3 comps)
    inv = np.linalg.inv(E)                                 # columns: grads of lambda_1..3
    g = np.empty((len(Tc), 4, 3))
    g[:, 1:] = inv.transpose(0, 2, 1)
    g[:, 0] = -g[:, 1:].sum(axis=1)
    return g


def tet_interpolant_gradients(V, T, values) -> np.ndarray:
    r"""Gradient of the P1 interpolant of the vertex ``values`` in each tet, ``(k, 3)``:
    :math:`\nabla f_t = \sum_i f(T[t, i])\, \nabla\lambda_i` (:func:`tet_p1_gradients`);
    exact for a linear function.

    Raises
    ------
    ValueError
        Bad shapes or dtypes (``values`` must be real, shape ``(n,)``), indices out of range.
    numpy.linalg.LinAlgError
        A tet is exactly flat.
    """
    Vc, Tc = _mesh(V, T, "T", 4)
    f = np.asarray(values)
    if f.dtype == bool or not (np.issubdtype(f.dtype, np.floating)
                               or np.issubdtype(f.dtype, np.integer)):
        raise ValueError(f"values must be a real array, got dtype {f.dtype}")
    if f.shape != (len(Vc),):
        raise ValueError(f"values must have shape ({len(Vc)},) (one value per vertex), got "
                         f"{f.shape}")
    return np.einsum("tic,ti->tc", tet_p1_gradients(Vc, Tc), f[Tc])


# --------------------------------------------------------------------------- frames


def power_of_two_unit(x):
    """The power of two ``2^(e-1) <= x < 2^e`` of positive ``x`` (scalar or array): dividing by
    it is exact and leaves values in [1, 2), and it is finite for every finite ``x`` (a unit
    from ``2^round(log2 x)`` overflows to inf near the float64 maximum). The scale by which
    the decompositions normalise coordinates, weights and fields."""
    return np.ldexp(1.0, np.frexp(x)[1] - 1)


def tangent_frames(normals) -> np.ndarray:
    r"""An orthonormal basis :math:`(e_1, e_2)` of the plane normal to each unit vector ``n``,
    ``(k, 2, 3)`` (``[:, 0]`` is :math:`e_1`, ``[:, 1]`` is :math:`e_2`).

    :math:`e_1 = n \times a / |n \times a|` with :math:`a = e_x` when :math:`|n_x| < 0.9`,
    else :math:`a = e_y`; :math:`e_2 = n \times e_1`, so :math:`(e_1, e_2, n)` is a
    right-handed orthonormal frame. ``normals`` must be unit vectors (for other lengths
    :math:`e_2` has the length of ``n``).
    """
    n = _unit_vectors(normals, "normals")
    a = np.where(np.abs(n[:, :1]) < _FRAME_SWITCH, [[1.0, 0, 0]], [[0, 1.0, 0]])
    e1 = np.cross(n, a)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(n, e1)
    return np.stack([e1, e2], axis=1)
