r"""Operators on a tetrahedral band around a level set (report Section 2.1, 2.3), all sparse.

Layouts: a tet-based vector field is ``(k, 3)``, flattened ``u.reshape(-1)`` (entry
``3 t + c``); a corner field has one value per (tet, local vertex): corner ``4 t + i`` is vertex
``T[t, i]`` seen from tet ``t``. Interior faces :math:`F^i` are the triangles shared by two tets,
in the row order of ``sc.simplices(2)`` restricted to them; for such a face ``f`` with sorted
vertices, :math:`t_1` is the tet whose (positive) orientation induces the sorted orientation on
``f`` (``boundary(3, oriented=True)[f, t_1] = +1``), so the unit normal
:math:`n_f = (b - a) \times (c - a) / |\cdot|` points from :math:`t_1` into :math:`t_2`.

:math:`n_t = \nabla\phi_t / |\nabla\phi_t|` is the unit gradient of the P1 interpolant of
:math:`\phi` in tet ``t``; :math:`\Pi_\phi = I - n_t n_t^T` projects onto the level sets.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from dec import SimplicialComplex
from dec.geometry import (
    ROUNDOFF_RTOL,
    TINY,
    VANISH_RTOL,
    tet_interpolant_gradients,
    tet_p1_gradients,
    tet_signed_volumes,
    triangle_double_normals,
)

__all__ = [
    "InteriorFaces",
    "continuity",
    "corner_rotated_gradient",
    "curl_3d",
    "gradient_3d",
    "interior_faces",
    "level_set_normals",
    "masses",
    "normal_operator",
    "projected_gradient",
    "projector",
    "tangential_curl",
    "tet_gradients",
    "tet_volumes",
]


def tet_volumes(V: np.ndarray, T: np.ndarray) -> np.ndarray:
    r"""Signed volumes :math:`\det[b-a, c-a, d-a]/6` ``(k,)`` (positive for positive tets);
    ``dec.geometry.tet_signed_volumes``."""
    return tet_signed_volumes(V, T)


def tet_gradients(V: np.ndarray, T: np.ndarray) -> np.ndarray:
    r"""Gradients of the barycentric coordinates, ``(k, 4, 3)``: ``[t, i]`` is
    :math:`\nabla B_{T[t,i], t} = n_{(j,k,l)} / (6 v_t)` (report 2.1), the inward area normal of
    the opposite face over six times the volume; computed as the rows of the inverse edge
    matrix (``dec.geometry.tet_p1_gradients``)."""
    return tet_p1_gradients(V, T)


def gradient_3d(V: np.ndarray, T: np.ndarray, n_vertices: int, *,
                gradients: np.ndarray | None = None) -> sp.csr_matrix:
    r"""``G`` (``3|T| x |V|``): :math:`(G f)_t = \sum_{i} f_{T[t,i]} \nabla B_{i,t}`.

    ``gradients``: :func:`tet_gradients` of ``(V, T)`` when the caller already has them."""
    g = tet_gradients(V, T) if gradients is None else gradients
    k = len(T)
    data = np.ascontiguousarray(g.transpose(0, 2, 1)).reshape(-1)       # [t, c, i]
    return sp.csr_matrix((data, _gradient_indices(T, n_vertices),
                          np.arange(0, 12 * k + 1, 4, dtype=_index_dtype(12 * k))),
                         shape=(3 * k, n_vertices))


def _gradient_indices(T: np.ndarray, n_vertices: int) -> np.ndarray:
    """Column indices of the gradient pattern, ``T[t, i]`` for row ``(t, c)``, made in
    scipy's index type (no int64 copy cast afterwards: 12 entries per tet)."""
    Ti = np.asarray(T).astype(_index_dtype(n_vertices), copy=False)
    return np.broadcast_to(Ti[:, None, :], (len(Ti), 3, 4)).reshape(-1)


def projected_gradient(V: np.ndarray, T: np.ndarray, n_vertices: int, normals: np.ndarray, *,
                       gradients: np.ndarray | None = None) -> sp.csr_matrix:
    r""":math:`G_\phi = \Pi_\phi G` (``3|T| x |V|``, report 2.1), written directly: row
    ``(t, c)`` holds :math:`\nabla B_{i,t} - n_t (n_t \cdot \nabla B_{i,t})` (component
    ``c``) at the columns ``T[t, i]``, the pattern of :func:`gradient_3d` (the sparse
    product ``projector(normals) @ gradient_3d(...)`` gives the same matrix to round-off
    and cost 0.9 s at 1e6 tets).

    ``gradients``: :func:`tet_gradients` of ``(V, T)`` when the caller already has them."""
    g = tet_gradients(V, T) if gradients is None else gradients
    k = len(T)
    gp = g - np.einsum("tic,tc->ti", g, normals)[:, :, None] * normals[:, None, :]
    data = np.ascontiguousarray(gp.transpose(0, 2, 1)).reshape(-1)      # [t, c, i]
    return sp.csr_matrix((data, _gradient_indices(T, n_vertices),
                          np.arange(0, 12 * k + 1, 4, dtype=_index_dtype(12 * k))),
                         shape=(3 * k, n_vertices))


def level_set_normals(V: np.ndarray, T: np.ndarray, values: np.ndarray, *,
                      gradients: np.ndarray | None = None) -> np.ndarray:
    r"""Unit normals :math:`n_t = \nabla\phi_t / |\nabla\phi_t|` ``(k, 3)`` of the P1 interpolant.

    ``gradients``: :func:`tet_gradients` of ``(V, T)`` when the caller already has them (the
    same sum as ``dec.geometry.tet_interpolant_gradients``, bit for bit).

    Raises
    ------
    ValueError
        If :math:`\nabla\phi` vanishes in a tet (relative to the largest gradient).
    """
    if gradients is None:
        grad = tet_interpolant_gradients(V, T, values)
    else:
        grad = np.einsum("tic,ti->tc", gradients, np.asarray(values)[T])
    norm = np.linalg.norm(grad, axis=1)
    bad = np.nonzero(norm <= VANISH_RTOL * max(norm.max(), TINY))[0]
    if bad.size:
        raise ValueError(f"grad phi vanishes in {bad.size} tet(s) (first: tet {int(bad[0])} "
                         f"{T[bad[0]].tolist()}); the method needs a non-vanishing gradient")
    return grad / norm[:, None]


def _block_diag3(blocks: np.ndarray) -> sp.csr_matrix:
    """Block-diagonal CSR from ``(k, 3, 3)`` blocks."""
    k = len(blocks)
    indices = (3 * np.arange(k)[:, None, None] + np.arange(3)[None, None, :]).repeat(3, axis=1)
    return sp.csr_matrix((blocks.reshape(-1), indices.reshape(-1),
                          np.arange(0, 9 * k + 1, 3)), shape=(3 * k, 3 * k))


def projector(normals: np.ndarray) -> sp.csr_matrix:
    r""":math:`\Pi_\phi` (``3|T| x 3|T|``): blocks :math:`I - n_t n_t^T`.

    The projected gradient is :math:`G_\phi = \Pi_\phi G` (report 2.1).
    """
    return _block_diag3(np.eye(3)[None] - normals[:, :, None] * normals[:, None, :])


def normal_operator(normals: np.ndarray) -> sp.csr_matrix:
    r""":math:`\perp_\phi` (``|T| x 3|T|``), report 2.3.3.

    :math:`(\perp_\phi u)_t = u_t \cdot n_t`; zero iff ``u`` is tangential.
    """
    k = len(normals)
    return sp.csr_matrix((normals.reshape(-1), np.arange(3 * k), np.arange(0, 3 * k + 1, 3)),
                         shape=(k, 3 * k))


class InteriorFaces:
    """Interior faces of a tet complex: indices into ``sc.simplices(2)``, their two tets
    (``t1``: normal points out of it; ``t2``), unit normals, areas, vertices."""

    def __init__(self, sc: SimplicialComplex, V: np.ndarray) -> None:
        B = sc.boundary(3, oriented=True)
        cc = np.diff(B.indptr)
        self.index = np.nonzero(cc == 2)[0]
        p = B.indptr[self.index]
        first, second = B.indices[p], B.indices[p + 1]
        s = B.data[p]
        if np.any(s * B.data[p + 1] >= 0):
            raise ValueError("tets are not consistently oriented (orient them positively)")
        self.t1 = np.where(s > 0, first, second)
        self.t2 = np.where(s > 0, second, first)
        self.vertices = sc.simplices(2)[self.index]
        n = triangle_double_normals(V, self.vertices)
        self.area = 0.5 * np.linalg.norm(n, axis=1)
        self.normal = n / (2.0 * self.area[:, None])

    def __len__(self) -> int:
        return len(self.index)


def interior_faces(sc: SimplicialComplex, V: np.ndarray) -> InteriorFaces:
    """See :class:`InteriorFaces`."""
    return InteriorFaces(sc, V)


def _index_dtype(largest: int):
    """scipy's index type for a sparse matrix whose indices reach ``largest``: int32 when it
    fits (what the constructor would cast int64 indices to, with a copy)."""
    return np.int32 if largest < np.iinfo(np.int32).max else np.int64


def _face_rows(faces: InteriorFaces, vec1: np.ndarray, vec2: np.ndarray, ncols: int):
    """Rows ``|f| (v_{t1} . vec1 - v_{t2} . vec2)``-type matrix for one output per face.

    Written straight into CSR with sorted indices (6 entries per row, the lower-numbered
    tet's three first: no sort pass)."""
    nf = len(faces)
    lo = np.minimum(faces.t1, faces.t2)
    hi = np.maximum(faces.t1, faces.t2)
    swap = faces.t1 > faces.t2
    # values and column indices written into their final arrays (no concatenated or
    # selected temporaries: at 1e6 tets each is 80-160 MB of fresh memory)
    vals = np.empty((nf, 2, 3))
    np.multiply(faces.area[:, None], vec1, out=vals[:, 0])      # t1's entries ...
    np.multiply(-faces.area[:, None], vec2, out=vals[:, 1])     # ... and t2's
    if swap.any():                                              # the lower tet first
        vals[swap] = vals[swap][:, ::-1]
    itype = _index_dtype(ncols)
    cols = np.empty((nf, 2, 3), dtype=itype)
    three = np.arange(3, dtype=itype)
    np.add((3 * lo).astype(itype)[:, None], three, out=cols[:, 0])
    np.add((3 * hi).astype(itype)[:, None], three, out=cols[:, 1])
    vals, cols = vals.reshape(-1), cols.reshape(-1)
    M = sp.csr_matrix((vals, cols, np.arange(0, 6 * nf + 1, 6, dtype=_index_dtype(6 * nf))),
                      shape=(nf, ncols))
    M.has_sorted_indices = True
    return M


def curl_3d(faces: InteriorFaces, n_tets: int) -> sp.csr_matrix:
    r"""``C_3`` (``3|F^i| x 3|T|``): :math:`(C_3 v)_f = |f| (v_1 - v_2) \times n_f` (report 2.1),
    the integral of the curl of the piecewise constant ``v`` over :math:`t_1 \cup t_2`.

    Row ``3 j + c`` is component ``c`` for interior face ``j``. :math:`C_3 G = 0`. Written
    straight into CSR with sorted indices, rows interleaved: 4 entries per row (component
    ``c`` of :math:`w \times n` does not involve :math:`w_c`; the structural zeros are not
    stored, which makes the products with ``C_3`` a third cheaper).
    """
    n = faces.normal
    nf = len(faces)
    # (w x n)_c = sum_d eps_{c d e} w_d n_e: row c involves w_d for the two d != c
    #   c = 0: w_1 n_2 - w_2 n_1;  c = 1: -w_0 n_2 + w_2 n_0;  c = 2: w_0 n_1 - w_1 n_0
    coef = np.empty((nf, 3, 2))
    coef[:, 0, 0], coef[:, 0, 1] = n[:, 2], -n[:, 1]
    coef[:, 1, 0], coef[:, 1, 1] = -n[:, 2], n[:, 0]
    coef[:, 2, 0], coef[:, 2, 1] = n[:, 1], -n[:, 0]
    coef *= faces.area[:, None, None]
    dd = np.array([[1, 2], [0, 2], [0, 1]])                  # the columns d of row c
    lo = np.minimum(faces.t1, faces.t2)
    hi = np.maximum(faces.t1, faces.t2)
    sign = np.where(faces.t1 < faces.t2, 1.0, -1.0)[:, None, None]   # of the lower tet
    # [f, c, (lo d | hi d)], written into the final arrays (no concatenated temporaries)
    vals = np.empty((nf, 3, 4))
    np.multiply(sign, coef, out=vals[:, :, :2])
    np.negative(vals[:, :, :2], out=vals[:, :, 2:])
    itype = _index_dtype(3 * n_tets)
    cols = np.empty((nf, 3, 4), dtype=itype)
    dd = dd.astype(itype)
    np.add((3 * lo).astype(itype)[:, None, None], dd, out=cols[:, :, :2])
    np.add((3 * hi).astype(itype)[:, None, None], dd, out=cols[:, :, 2:])
    C = sp.csr_matrix((vals.reshape(-1), cols.reshape(-1),
                       np.arange(0, 12 * nf + 1, 4, dtype=_index_dtype(12 * nf))),
                      shape=(3 * nf, 3 * n_tets))
    C.has_sorted_indices = True
    return C


def tangential_curl(faces: InteriorFaces, V: np.ndarray, values: np.ndarray,
                    n_tets: int) -> tuple[sp.csr_matrix, np.ndarray]:
    r"""``C_phi`` (``|F^i| x 3|T|``): :math:`(C_\phi v)_f = |f| (v_1 - v_2) \cdot \tau_f` (report
    2.1), with :math:`\tau_f` the unit direction tangent to ``f`` and to the level sets of
    :math:`\phi` on both sides.

    The report writes :math:`\tau_f = \nabla\phi_1 \times \nabla\phi_2 / |\cdot|`. The P1
    interpolant is continuous across ``f`` (:math:`\nabla\phi_2 = \nabla\phi_1 + \alpha n_f`), so
    that direction is the level line of :math:`\phi` restricted to the face: for the face
    ``(a, b, c)``, :math:`\tau_f \propto (\phi_b - \phi_a)(c - a) - (\phi_c - \phi_a)(b - a)`,
    a combination of face edges along which the linear :math:`\phi` is constant. We use this
    form: it uses only face data, is defined when :math:`\alpha = 0` (the report's is then
    0/0), and :math:`\tau_f \perp \nabla\phi_1, \nabla\phi_2` holds to round-off relative to
    the variation of :math:`\phi` over the face. If :math:`\phi` is constant on ``f`` the face
    lies in a level set and any in-plane direction is normal to both gradients (we take the
    first edge). Hence :math:`C_\phi G_\phi = 0` and :math:`M_T^{-1} C_\phi^T g` is tangential.

    Returns the matrix and :math:`\tau` ``(|F^i|, 3)``.
    """
    a, b, c = (faces.vertices[:, i] for i in range(3))
    pa, pb, pc = V[a], V[b], V[c]
    fa, fb, fc = values[a], values[b], values[c]
    tau = (fb - fa)[:, None] * (pc - pa) - (fc - fa)[:, None] * (pb - pa)
    norm = np.linalg.norm(tau, axis=1)
    scale = np.abs(np.stack([fb - fa, fc - fa], axis=1)).max(axis=1) * \
        np.linalg.norm(pb - pa, axis=1)
    flat = norm <= ROUNDOFF_RTOL * np.maximum(scale, TINY)
    if flat.any():                       # phi constant on the face: any in-plane direction
        tau[flat] = (pb - pa)[flat]
        norm[flat] = np.linalg.norm(tau[flat], axis=1)
    tau = tau / norm[:, None]
    return _face_rows(faces, tau, tau, 3 * n_tets), tau


def corner_rotated_gradient(V: np.ndarray, T: np.ndarray, normals: np.ndarray) -> sp.csr_matrix:
    r"""``JG_C`` (``3|T| x 4|T|``): the rotated gradient of a corner field,
    :math:`(JG_C g)_t = n_t \times \sum_i g_{4t+i} \nabla B_{i,t}` (report 2.3.2)."""
    g = tet_gradients(V, T)
    w = np.cross(normals[:, None, :], g)                     # (k, 4, 3)
    k = len(T)
    data = np.ascontiguousarray(w.transpose(0, 2, 1)).reshape(-1)       # [t, c, i]
    indices = (4 * np.arange(k)[:, None, None] + np.arange(4)[None, None, :]).repeat(
        3, axis=1).reshape(-1)
    return sp.csr_matrix((data, indices, np.arange(0, 12 * k + 1, 4)), shape=(3 * k, 4 * k))


def _local_index(T: np.ndarray, tets: np.ndarray, verts: np.ndarray) -> np.ndarray:
    """Position of vertex ``verts[j]`` in row ``T[tets[j]]``."""
    pos = np.argmax(T[tets] == verts[:, None], axis=1)
    if not np.all(T[tets, pos] == verts):  # pragma: no cover - faces come from T
        raise ValueError("internal error: vertex not in tet")
    return pos


def continuity(faces: InteriorFaces, T: np.ndarray) -> sp.csr_matrix:
    r"""``K`` (``3|F^i| x 4|T|``): for each interior face and each of its 3 vertices ``v``,
    :math:`(K g)_{(f, v)} = g_{(v, t_1)} - g_{(v, t_2)}` (report 2.3.2: neighbouring corners of
    the same vertex). :math:`K g = 0` iff ``g`` is continuous (the star of a vertex of a manifold
    tet mesh is connected through faces)."""
    nf = len(faces)
    rows, cols, vals = [], [], []
    for j in range(3):
        v = faces.vertices[:, j]
        r = 3 * np.arange(nf) + j
        rows += [r, r]
        cols += [4 * faces.t1 + _local_index(T, faces.t1, v),
                 4 * faces.t2 + _local_index(T, faces.t2, v)]
        vals += [np.ones(nf), -np.ones(nf)]
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(3 * nf, 4 * len(T)))


def masses(V: np.ndarray, T: np.ndarray, faces: InteriorFaces) -> dict[str, np.ndarray]:
    r"""Diagonals of the mass matrices (report 2.1-2.3), each a 1D array:

    * ``M_T`` (``3|T|``): tet volume on each component; ``M_T_star`` = ``M_T`` / its trace
      (the normalised mass of 2.3.1, diagonal summing to 1);
    * ``M_V`` (``|V|``): barycentric vertex volumes :math:`\sum_{t \ni v} |t|/4`;
    * ``M_Fi`` (``|F^i|``): :math:`(|t_1| + |t_2|)/4`, the barycentric share of an interior face;
    * ``M_C`` (``3|F^i|``): weight of each corner pair of ``K``: :math:`(|t_1| + |t_2|)/8`, the
      mean barycentric corner volume :math:`|t|/4` of the two corners (the report's Voronoi cell
      pieces :math:`|\mathrm{Vor}(v) \cap t|` become signed on non-well-centred tets, which would
      break positivity; barycentric pieces keep the metric positive).
    """
    vol = tet_volumes(V, T)
    if np.any(vol <= 0):
        bad = int(np.nonzero(vol <= 0)[0][0])
        raise ValueError(f"tet {bad} {T[bad].tolist()} has non-positive volume {vol[bad]:.3e}: "
                         "orient tets positively and remove degenerate ones")
    MT = np.repeat(vol, 3)
    MV = np.bincount(T.reshape(-1), weights=np.repeat(vol / 4.0, 4), minlength=len(V))
    pair = vol[faces.t1] + vol[faces.t2]
    return {"M_T": MT, "M_T_star": MT / MT.sum(), "M_V": MV, "M_Fi": pair / 4.0,
            "M_C": np.repeat(pair / 8.0, 3)}
