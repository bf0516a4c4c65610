r"""Face-based operators on a closed oriented triangle mesh (report Section 1.1).

Layout: a face-based tangent field is an ``(m, 3)`` array; as a vector it is ``v.reshape(-1)``
(interleaved: entry ``3 t + c`` is component ``c`` of face ``t``). Edges are the rows of
``sc.simplices(1)`` oriented from the smaller to the larger label; faces keep the input order
and the (consistent) input orientation, whose normal :math:`n_t = (b-a)\times(c-a)/|\cdot|`
defines the rotation :math:`J u = n_t \times u`.

All matrices are scipy.sparse CSR; no ``(elements x elements)`` dense matrix is formed.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from dec import SimplicialComplex
from dec.geometry import triangle_areas, triangle_normals, triangle_p1_gradients

__all__ = [
    "assemble",
    "barycentric_gradients",
    "curl",
    "face_areas",
    "face_mass",
    "face_normals",
    "gradient",
    "local_potential_field",
    "local_potential_operator",
    "rotated_edge_gradient",
]


def face_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    r""":math:`a_t = \tfrac12 |(b - a) \times (c - a)|`, shape ``(m,)``
    (``dec.geometry.triangle_areas``)."""
    return triangle_areas(V, F)


def face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    r"""Unit normals :math:`n_t = (b-a)\times(c-a) / 2 a_t` of the oriented faces ``(m, 3)``
    (``dec.geometry.triangle_normals``; NaN rows for zero-area faces, which
    :class:`hodge.explicit.Decomposer` refuses beforehand)."""
    return triangle_normals(V, F, degenerate="nan")


def barycentric_gradients(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    r"""Gradients of the hat functions, ``(m, 3, 3)``: ``[t, i]`` is :math:`\nabla B_{F[t,i],t}`.

    :math:`\nabla B_{i,t} = n_t \times e_{jk} / (2 a_t)` for the oriented face ``(i, j, k)``
    (report 1.1); equivalently :math:`h/|h|^2` with :math:`h` the altitude vector from edge
    ``jk`` to vertex ``i`` (independent of the orientation). Computed by
    ``dec.geometry.triangle_p1_gradients``.
    """
    return triangle_p1_gradients(V, F)


def gradient(V: np.ndarray, F: np.ndarray, n_vertices: int,
             g: np.ndarray | None = None) -> sp.csr_matrix:
    r"""``G_V`` (``3|F| x |V|``), report 1.1: :math:`(G_V f)_t = \sum_{v \in t} f_v \nabla B_{v,t}`.

    Tangent and constant per face; the kernel is the constants on each component. ``g``: the
    :func:`barycentric_gradients`, when already computed.
    """
    if g is None:
        g = barycentric_gradients(V, F)                   # (m, 3 corners, 3 comps)
    m = len(F)
    # row 3t + c holds the three corners of face t: build CSR directly (no duplicates)
    data = np.ascontiguousarray(g.transpose(0, 2, 1)).reshape(-1)       # [t, c, i]
    idx = _index_dtype(max(9 * m, n_vertices))
    indices = np.broadcast_to(F.astype(idx, copy=False)[:, None, :], (m, 3, 3)).reshape(-1)
    indptr = np.arange(0, 9 * m + 1, 3, dtype=idx)
    return sp.csr_matrix((data, indices, indptr), shape=(3 * m, n_vertices))


def _index_dtype(largest: int):
    """The index dtype scipy keeps for a CSR matrix whose indices reach ``largest`` (int32
    when it fits): index arrays made in it are not copied by a cast."""
    return np.int32 if largest < 2 ** 31 - 1 else np.int64


def face_mass(V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
    r"""``M_X`` (``3|F| x 3|F|``): diagonal, face area repeated on the 3 components, so that
    :math:`\langle u, v\rangle = \int_S u\cdot v = u^T M_X v` for face-constant fields."""
    return sp.diags(np.repeat(face_areas(V, F), 3)).tocsr()


def curl(sc: SimplicialComplex, V: np.ndarray) -> sp.csr_matrix:
    r"""``C`` (``|E| x 3|F|``), finite-volume curl of report 1.1.

    :math:`(Cv)_e = (v_{t_1} - v_{t_2}) \cdot e` for edge ``e = (a, b)``, ``a < b``, vector
    :math:`p_b - p_a`, with :math:`t_1` the face on its left (whose orientation traverses
    ``a -> b``) and :math:`t_2` the face on its right: the circulation of ``v`` around the
    boundary of :math:`t_1 \cup t_2` (Stokes). In matrix form
    ``C[e, 3t + c] = boundary(2, oriented=True)[e, t] * (p_b - p_a)[c]``; ``C G_V = 0`` because
    gradients are tangent-continuous across edges.
    """
    B = sc.boundary(2, oriented=True)          # CSR, column (face) indices sorted per row
    E = sc.simplices(1)
    evec = V[E[:, 1]] - V[E[:, 0]]
    row = np.repeat(np.arange(B.shape[0]), np.diff(B.indptr))
    # each entry (e, t) of B becomes the three columns 3t, 3t + 1, 3t + 2 of row e, in order
    idx = _index_dtype(3 * max(B.nnz, B.shape[1]))
    cols = (3 * B.indices.astype(idx, copy=False)[:, None] + np.arange(3, dtype=idx)).ravel()
    return sp.csr_matrix(((B.data[:, None] * evec[row]).ravel(), cols,
                          3 * B.indptr.astype(idx, copy=False)),
                         shape=(B.shape[0], 3 * B.shape[1]))


def assemble(sc: SimplicialComplex, V: np.ndarray, F: np.ndarray,
             weights: np.ndarray, edge: bool = True,
             g: np.ndarray | None = None) -> dict[str, sp.csr_matrix]:
    r"""Every operator of the explicit decomposition for face weights :math:`w_t` (the
    inner product :math:`M = \operatorname{diag}(w_t I_3)`), with the gradients of the hat
    functions computed once and no COO sorts:

    * ``G_V`` (:func:`gradient`) and ``C`` (:func:`curl`), written straight into CSR arrays;
    * ``JG_E`` :math:`= M^{-1} C^T` and ``D`` :math:`= G_V^T M`: the transposes (one
      CSR-to-CSC pass each) with their entries scaled, the same values as the products with
      the diagonal :math:`M^{\pm 1}`;
    * ``L_V = D G_V`` and ``L_E = C JG_E`` as sparse products (direct assembly from the
      :math:`3 \times 3` element matrices was measured slower: its COO-to-CSR conversion of
      9 entries per face costs more than the products).

    At 1e6 faces (2 cores, loaded): 1.2 s instead of 1.7 s for the products and conversions
    of before; the gradients are 0.6 s of it.
    ``edge=False`` leaves out ``JG_E`` and ``L_E`` (:func:`edge_operators` makes them), which
    a decomposition whose divergence-free part is a complement needs only for ``g``; ``g``:
    the :func:`barycentric_gradients`, when already computed.
    """
    n = sc.n_simplices(0)
    w3 = np.repeat(np.asarray(weights, dtype=np.float64), 3)
    G = gradient(V, F, n, g=barycentric_gradients(V, F) if g is None else g)
    C = curl(sc, V)
    D = G.T.tocsr()
    D.data *= w3[D.indices]
    out = {"G_V": G, "C": C, "D": D, "L_V": (D @ G).tocsr()}
    if edge:
        out.update(edge_operators(C, weights))
    return out


def edge_operators(C: sp.csr_matrix, weights: np.ndarray) -> dict[str, sp.csr_matrix]:
    r"""``JG_E`` :math:`= M^{-1} C^T` (the transpose of the curl, entries scaled) and
    ``L_E = C JG_E`` for face weights :math:`w_t`."""
    w3 = np.repeat(np.asarray(weights, dtype=np.float64), 3)
    JG = C.T.tocsr()                                           # rows 3t + c
    JG.data *= (1.0 / w3)[np.repeat(np.arange(len(w3)), np.diff(JG.indptr))]
    return {"JG_E": JG, "L_E": (C @ JG).tocsr()}


def rotated_edge_gradient(sc: SimplicialComplex, V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
    r"""``J G_E`` computed directly (report 1.1, Remark): the rotation by :math:`\pi/2` of the
    mid-edge (Crouzeix-Raviart) gradient.

    The mid-edge hat function of edge ``e`` in face ``t`` is :math:`\psi_e = 1 - 2 B_{o,t}` with
    ``o`` the vertex opposite ``e``, so :math:`(J G_E g)_t = \sum_{e \in t} g_e\, n_t \times
    (-2 \nabla B_{o,t})`. Independent of :func:`curl`; the report states that it equals
    :math:`M_X^{-1} C^T` in 2D, and the tests check it to round-off.
    """
    g = barycentric_gradients(V, F)
    n = face_normals(V, F)
    m = len(F)
    rows, cols, vals = [], [], []
    for i in range(3):                                   # corner i is opposite edge (j, k)
        j, k = (i + 1) % 3, (i + 2) % 3
        e = sc.index(1, F[:, [j, k]])
        w = np.cross(n, -2.0 * g[:, i])
        rows.append(3 * np.arange(m)[:, None] + np.arange(3))
        cols.append(np.broadcast_to(e[:, None], (m, 3)))
        vals.append(w)
    R = sp.csr_matrix((np.concatenate(vals).ravel(),
                       (np.concatenate(rows).ravel(), np.concatenate(cols).ravel())),
                      shape=(3 * m, sc.n_simplices(1)))
    R.sum_duplicates()
    return R


def local_potential_operator(sc: SimplicialComplex, V: np.ndarray, F: np.ndarray,
                             g: np.ndarray | None = None) -> sp.csr_matrix:
    r"""The linear map ``L`` (``3|F| x |E|``) of :func:`local_potential_field`:
    :math:`(L\omega)_t = s_{ab}\,\omega(ab)\nabla B_b + s_{ac}\,\omega(ac)\nabla B_c`
    (:math:`s = \pm 1` the orientation of the sorted edge relative to the face's), two
    entries per row; ``L @ W`` turns a block of cochains into a block of fields at once.
    ``g``: the :func:`barycentric_gradients`, when already computed."""
    if g is None:
        g = barycentric_gradients(V, F)
    m = len(F)
    e_ab = sc.index(1, F[:, [0, 1]])
    e_ac = sc.index(1, F[:, [0, 2]])
    s_ab = np.where(F[:, 0] < F[:, 1], 1.0, -1.0)
    s_ac = np.where(F[:, 0] < F[:, 2], 1.0, -1.0)
    data = np.stack([s_ab[:, None] * g[:, 1], s_ac[:, None] * g[:, 2]], axis=2)   # (m, 3, 2)
    cols = np.broadcast_to(np.stack([e_ab, e_ac], axis=1)[:, None, :], (m, 3, 2))
    L = sp.csr_matrix((data.reshape(-1), cols.reshape(-1), np.arange(0, 6 * m + 1, 2)),
                      shape=(3 * m, sc.n_simplices(1)))
    L.sum_duplicates()
    return L


def local_potential_field(sc: SimplicialComplex, V: np.ndarray, F: np.ndarray,
                          omega: np.ndarray) -> np.ndarray:
    r"""Face-constant field of a closed 1-cochain: on each face the gradient of the linear
    function with :math:`f_a = 0, f_b = \omega(ab), f_c = \omega(ac)`, i.e.
    :math:`u_t = \omega(ab)\nabla B_b + \omega(ac)\nabla B_c`. Its tangential components
    along each edge equal :math:`\omega(e)/|e|`, so :math:`C u = 0` and ``u`` integrates to
    :math:`\omega` along every edge (exactly when :math:`d\omega = 0` on the face).

    ``omega`` is ``(n_E,)`` or ``(n_E, c)``; returns ``(m, 3)`` or ``(c, m, 3)``
    (:func:`local_potential_operator` gives the ``(3m, c)`` block directly).
    """
    omega = np.asarray(omega, dtype=np.float64)
    cols = omega.reshape(len(omega), -1)
    out = local_potential_operator(sc, V, F) @ cols                    # (3m, c)
    out = out.T.reshape(cols.shape[1], len(F), 3)
    return out[0] if omega.ndim == 1 else out
