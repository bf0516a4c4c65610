r"""Marching tetrahedra with the interpolation matrices of the report (Section 2.3).

:func:`marching_tets` extracts the level set :math:`\{\phi = \ell\}` of the piecewise-linear
interpolant of vertex values :math:`\phi` on a tetrahedral mesh ``(V, T)`` and returns a
:class:`LevelSetMesh` holding the triangle mesh :math:`\mathcal{M}^0 = (V^0, F^0)` together with

* :math:`B_\mathcal{V}` (report 2.3.1), ``(n0, n)``: the barycentric weights of each level-set
  vertex on its crossing ambient edge, so that ``B_V @ f`` is the linear interpolant of any
  vertex function ``f`` at the level-set vertices (``B_V @ V == V0``, ``B_V @ phi == level``);
* :math:`B_\mathcal{F}` (report 2.3.2), ``(e0, 4|T|)``: interpolation of a corner-based
  potential :math:`g^\mathcal{C}` (corner ``c = 4 t + i`` is local vertex ``i`` of tet ``T[t]``)
  to the midpoint of every level-set edge.

Conventions (all vectorised, no Python loop over tetrahedra):

* **Sign rule.** A vertex is *positive* when ``values >= level``, negative when
  ``values < level``. An ambient edge *crosses* when one endpoint is negative and the other
  positive; it carries exactly one level-set vertex (shared by every tet around the edge). This
  is the level set of ``level - eps`` for an infinitesimal ``eps > 0``, so the combinatorics is
  always that of a generic level (a closed 2-manifold inside a closed tet manifold), but a
  vertex whose value equals ``level`` exactly puts level-set vertices *on* that ambient vertex
  (``vertex_t`` is 0 or 1) and gives zero-area triangles. :func:`marching_tets` does not snap
  values: it reports the count in :attr:`LevelSetMesh.n_degenerate` and the smallest triangle
  area relative to the mean in :attr:`LevelSetMesh.min_area_ratio`; the caller (the band
  builder) is expected to snap such values away from the level beforehand. No NaN is ever
  produced.
* **Vertex order.** Level-set vertices are ordered by their crossing ambient edge ``(a, b)``,
  ``a < b``, lexicographically; ``vertex_t`` is the parameter from ``a`` to ``b``.
* **Triangles.** A tet with one or three positive vertices gives one triangle; a tet with two
  gives a planar convex quadrilateral split into two triangles along its **shorter diagonal**
  (ties: the diagonal joining the crossings of edges ``(p1, q1)`` and ``(p2, q2)``, with
  ``p1 < p2`` the local indices of the positive vertices and ``q1 < q2`` of the negative ones).
  Triangles are listed tet by tet in the row order of ``T`` (``face_tet`` non-decreasing).
* **Orientation.** The normal ``(b - a) x (c - a)`` of every triangle points towards increasing
  values (outwards for a signed distance function), whatever the orientation of the tets: the
  triangle is flipped in tets of negative signed volume (in a flat tet it keeps the orientation
  of a positive one).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, fields
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from dec._validate import as_field, as_index_array, as_points, as_real
from dec.geometry import tet_signed_volumes, triangle_double_normals

__all__ = ["LevelSetMesh", "marching_tets"]

# local edges of a tet, in the order used by every table below
_LOCAL_EDGES = np.array(list(itertools.combinations(range(4), 2)), dtype=np.int64)
_EDGE_INDEX = {tuple(e): i for i, e in enumerate(_LOCAL_EDGES.tolist())}
_CORNER_WEIGHTS = np.array([1, 2, 4, 8], dtype=np.uint8)
# values beyond this magnitude are scaled down before differences are taken (no overflow)
_OVERFLOW_SCALE = 1e300


def _local_edge(i: int, j: int) -> int:
    return _EDGE_INDEX[(min(i, j), max(i, j))]


def _build_tables():
    """Case tables for the 16 sign patterns (bit ``i`` set: local vertex ``i`` positive).

    ``tri[c]``: the 3 local edges of the single triangle (codes with 1 or 3 positives);
    ``quad[c]``: the 4 local edges of the quadrilateral in cyclic order (codes with 2
    positives), starting at ``(p1, q1)`` so that ``quad[c][0]``-``quad[c][2]`` is the
    ``(p1, q1)``-``(p2, q2)`` diagonal. Both are oriented for a tet of positive volume: normal
    towards the positive vertices. The orientation is checked numerically on the reference tet
    with values +1 / -1 (crossings at edge midpoints); it does not depend on the values, since
    the level-set polygon stays non-degenerate while its vertices move inside their edges.
    """
    X = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    tri = np.full((16, 3), -1, dtype=np.int64)
    quad = np.full((16, 4), -1, dtype=np.int64)
    npos = np.zeros(16, dtype=np.int64)
    for c in range(16):
        P = [i for i in range(4) if c >> i & 1]
        N = [i for i in range(4) if not c >> i & 1]
        npos[c] = len(P)
        if len(P) in (0, 4):
            continue
        f = np.where([c >> i & 1 for i in range(4)], 1.0, -1.0)
        grad = np.linalg.solve(X[1:] - X[0], f[1:] - f[0])
        if len(P) == 2:
            (p1, p2), (q1, q2) = P, N
            cyc = [_local_edge(p1, q1), _local_edge(p1, q2), _local_edge(p2, q2),
                   _local_edge(p2, q1)]
        else:
            apex, rest = (P[0], N) if len(P) == 1 else (N[0], P)
            cyc = [_local_edge(apex, r) for r in rest]
        pts = X[_LOCAL_EDGES[cyc]].mean(axis=1)
        normal = triangle_double_normals(pts, [[0, 1, 2]])[0]
        if normal @ grad < 0:
            cyc = [cyc[0], *cyc[:0:-1]]            # reverse, keeping the first vertex
        if len(P) == 2:
            quad[c] = cyc
        else:
            tri[c] = cyc
    return tri, quad, npos


_TRI, _QUAD, _NPOS = _build_tables()


@dataclass(frozen=True, eq=False)
class LevelSetMesh:
    r"""The level set of a P1 function on a tet mesh, with its interpolation operators.

    Produced by :func:`marching_tets`; all arrays are read-only. ``n`` is the number of
    ambient vertices (rows of ``V``), ``k`` the number of tets.

    Attributes
    ----------
    V0 : (n0, 3) float64
        Level-set vertices, one per crossing ambient edge.
    F0 : (m0, 3) int64
        Triangles, normals ``(b - a) x (c - a)`` pointing towards increasing values.
    B_V : scipy.sparse.csr_matrix, (n0, n)
        :math:`B_\mathcal{V}`: row ``i`` holds ``1 - t`` at ``a`` and ``t`` at ``b`` for the
        crossing edge ``(a, b) = vertex_edge[i]``, ``t = vertex_t[i]`` (two stored entries per
        row; one is an explicit 0.0 when the crossing is at an ambient vertex).
    vertex_edge : (n0, 2) int64
        Ambient vertex labels ``a < b`` of each crossing edge.
    vertex_t : (n0,) float64
        Position in ``[0, 1]`` of the crossing from ``a`` to ``b``.
    face_tet : (m0,) int64
        Row of ``T`` whose tet contains each triangle.
    edges0 : (e0, 2) int64
        Edges of :math:`\mathcal{M}^0` in the order of
        ``SimplicialComplex(F0).simplices(1)`` (sorted rows, lexicographic).
    edge_kind : (e0,) int64
        3 when the edge lies in an ambient triangle (its two crossing edges share a vertex),
        4 when it lies inside a tet (the diagonal of a quadrilateral).
    edge_triangle : (e0, 3) int64
        Sorted ambient labels of the triangle containing a kind-3 edge, -1 for kind 4.
    edge_tet : (e0,) int64
        The tet containing a kind-4 edge, -1 for kind 3.
    B_F : scipy.sparse.csr_matrix, (e0, 4 k)
        :math:`B_\mathcal{F}`: interpolation of a corner potential (corner ``4 t + i`` is
        ``T[t, i]`` in tet ``t``) to the edge midpoints. Kind 4: the barycentric coordinates of
        the midpoint in its tet, on the tet's 4 corners. Kind 3: the barycentric coordinates of
        the midpoint in its ambient triangle, divided by the number of tets sharing that
        triangle, on the triangle's 3 corners in each of them (6 corners inside, 3 on the
        boundary of the tet mesh). Rows sum to 1. The tets around a triangle are found as the
        tets whose level-set polygon has the edge as a side, which for a conforming tet mesh
        are exactly the tets sharing that triangle. A crossing at an ambient vertex (see
        ``n_degenerate``) leaves explicit 0.0 entries in ``B_V`` and ``B_F``.
    n_degenerate : int
        Number of ambient vertices (referenced by ``T``) whose value equals ``level`` exactly.
    min_area_ratio : float
        Smallest triangle area divided by the mean area (0.0 if every area is 0).
    level : float
        The level that was extracted.
    """

    V0: np.ndarray
    F0: np.ndarray
    B_V: sp.csr_matrix
    vertex_edge: np.ndarray
    vertex_t: np.ndarray
    face_tet: np.ndarray
    edges0: np.ndarray
    edge_kind: np.ndarray
    edge_triangle: np.ndarray
    edge_tet: np.ndarray
    n_degenerate: int
    min_area_ratio: float
    level: float
    _corner_data: tuple | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        for f in fields(self):
            val = getattr(self, f.name)
            if isinstance(val, np.ndarray):
                val.setflags(write=False)
            elif sp.issparse(val):
                for arr in (val.data, val.indices, val.indptr):
                    arr.setflags(write=False)

    @cached_property
    def B_F(self) -> sp.csr_matrix:
        """:math:`B_\\mathcal{F}` (see the class docstring), assembled on first access:
        only the edge extrapolator of the implicit decomposition reads it, and its assembly
        was half of :func:`marching_tets` (the inputs it needs are kept, private copies)."""
        if self._corner_data is None:
            raise ValueError("this LevelSetMesh was made without the data of B_F")
        B = _corner_interpolator(*self._corner_data)
        for arr in (B.data, B.indices, B.indptr):
            arr.setflags(write=False)
        return B

    @property
    def n_vertices(self) -> int:
        """Number of level-set vertices ``n0``."""
        return len(self.V0)

    @property
    def n_faces(self) -> int:
        """Number of level-set triangles ``m0``."""
        return len(self.F0)

    def complex(self):
        """The level set as a :class:`dec.SimplicialComplex` (``points=V0``)."""
        from dec.complex import SimplicialComplex

        return SimplicialComplex(self.F0, points=self.V0)

    def __repr__(self) -> str:
        return (f"LevelSetMesh(level={self.level}, vertices={len(self.V0)}, "
                f"faces={len(self.F0)}, edges={len(self.edges0)}, "
                f"n_degenerate={self.n_degenerate}, min_area_ratio={self.min_area_ratio:.3g})")


# --------------------------------------------------------------------------- validation


def _check_inputs(V, T, values, level):
    Vc = as_points(V, "V", dim=3)
    n = len(Vc)
    if n == 0:
        raise ValueError("V is empty; a tet mesh needs vertices")
    Tc = as_index_array(T, "T", width=4)
    if len(Tc) == 0:
        raise ValueError("T is empty (shape (0, 4)); give at least one tetrahedron")
    big = Tc >= n
    if big.any():
        row = int(np.nonzero(big.any(axis=1))[0][0])
        raise ValueError(f"T row {row} {Tc[row].tolist()} has a vertex index >= {n} "
                         f"(V has {n} rows); indices must be in [0, {n})")
    srt = np.sort(Tc, axis=1)
    rep = (srt[:, 1:] == srt[:, :-1]).any(axis=1)
    if rep.any():
        row = int(np.nonzero(rep)[0][0])
        raise ValueError(f"T row {row} repeats a vertex: {Tc[row].tolist()}; "
                         "a tetrahedron needs 4 distinct vertices")
    vals = as_field(values, "values", n, what="vertex")
    return Vc, Tc, vals, as_real("level", level)


# --------------------------------------------------------------------------- main


def marching_tets(V, T, values, level=0.0) -> LevelSetMesh:
    r"""Level set ``{values = level}`` of the P1 interpolant on a tet mesh (marching tets).

    Parameters
    ----------
    V : (n, 3) float array
        Ambient vertex coordinates.
    T : (k, 4) int array
        Tetrahedra (any orientation; each row 4 distinct indices in ``[0, n)``).
    values : (n,) float array
        The function :math:`\phi` at the vertices.
    level : float, default 0.0
        The level :math:`\ell`.

    Returns
    -------
    LevelSetMesh
        ``V0, F0, B_V, vertex_edge, vertex_t, face_tet, edges0, edge_kind, edge_triangle,
        edge_tet, B_F, n_degenerate, min_area_ratio, level``; see the module docstring for the
        sign rule (``values >= level`` is positive), the quad split (shorter diagonal) and the
        orientation (normals towards increasing values).

    Raises
    ------
    ValueError
        Wrong shapes or dtypes, NaN/inf in ``V`` or ``values`` (naming the first bad vertex),
        indices of ``T`` out of range or repeated in a row, a non-finite ``level``, or a level
        that no edge crosses.

    Examples
    --------
    >>> from dec.primitives import kuhn_grid
    >>> V, T = kuhn_grid((8, 8, 8), (-1, -1, -1), (1, 1, 1))
    >>> ls = marching_tets(V, T, np.linalg.norm(V, axis=1) - 0.61)
    >>> ls.complex().betti_numbers()
    [1, 0, 1]
    >>> bool(np.allclose(ls.B_V @ V, ls.V0))
    True
    """
    Vc, Tc, vals, lev = _check_inputs(V, T, values, level)
    n, k = len(Vc), len(Tc)

    pos = vals >= lev
    code = (pos[Tc] * _CORNER_WEIGHTS).sum(axis=1, dtype=np.int64)
    active = np.nonzero((code != 0) & (code != 15))[0]
    if active.size == 0:
        used = vals[np.unique(Tc)]
        raise ValueError(f"the level set {lev} does not cross the mesh: values range "
                         f"[{used.min()}, {used.max()}]")
    Ta, ca = Tc[active], code[active]

    # ---- one level-set vertex per crossing ambient edge
    ea, eb = Ta[:, _LOCAL_EDGES[:, 0]], Ta[:, _LOCAL_EDGES[:, 1]]
    cross = pos[ea] != pos[eb]
    lo, hi = np.minimum(ea, eb)[cross], np.maximum(ea, eb)[cross]
    ukeys, inv = np.unique(lo * n + hi, return_inverse=True)
    eid = np.full(ea.shape, -1, dtype=np.int64)
    eid[cross] = inv.reshape(-1)
    a, b = ukeys // n, ukeys % n
    vertex_edge = np.stack([a, b], axis=1)
    t = _crossing_parameter(vals[a], vals[b], lev, vals)
    V0 = (1.0 - t)[:, None] * Vc[a] + t[:, None] * Vc[b]
    n0 = len(a)
    B_V = sp.csr_matrix((np.stack([1.0 - t, t], axis=1).ravel(),
                         vertex_edge.ravel(), np.arange(0, 2 * n0 + 1, 2)), shape=(n0, n))

    # ---- triangles, tet by tet
    F0, face_tet = _triangles(Vc, Ta, ca, active, eid, V0)

    # ---- edges of M0, their kind and their ambient simplex
    edges0, pe, pt = _edges_and_incidences(F0, n0, face_tet)
    e0 = len(edges0)
    Lu, Lw = vertex_edge[edges0[:, 0]], vertex_edge[edges0[:, 1]]
    shared = ((Lu[:, :1] == Lw) | (Lu[:, 1:] == Lw)).any(axis=1)
    edge_kind = np.where(shared, 3, 4).astype(np.int64)
    edge_triangle = np.full((e0, 3), -1, dtype=np.int64)
    if shared.any():
        # the three distinct labels of (a_u, b_u, a_w, b_w), sorted: a_u < b_u, and z is
        # the label of w's edge that u's edge lacks (min/max instead of a row sort)
        x, y = Lu[shared, 0], Lu[shared, 1]
        aw, bw = Lw[shared, 0], Lw[shared, 1]
        z = np.where((aw == x) | (aw == y), bw, aw)
        c0, c2 = np.minimum(x, z), np.maximum(y, z)
        edge_triangle[shared] = np.stack([c0, x + y + z - c0 - c2, c2], axis=1)

    # (edge, tet) incidences: every tet containing the edge's ambient simplex has the edge as a
    # side (kind 3) or diagonal (kind 4) of its level-set polygon
    count = np.bincount(pe, minlength=e0)
    edge_tet = np.full(e0, -1, dtype=np.int64)
    k4 = edge_kind[pe] == 4
    edge_tet[pe[k4]] = pt[k4]

    # B_F is assembled on first access from these (Tc copied: the caller may change T)
    corner_data = (Tc.copy(), vertex_edge, t, edges0, edge_kind, edge_triangle, pe, pt, count,
                   k)

    # smallest / mean triangle area, from |(b - a) x (c - a)| written out (no validation
    # pass over F0, which is ours)
    d1, d2 = V0[F0[:, 1]] - V0[F0[:, 0]], V0[F0[:, 2]] - V0[F0[:, 0]]
    areas = np.sqrt((d1[:, 1] * d2[:, 2] - d1[:, 2] * d2[:, 1]) ** 2
                    + (d1[:, 2] * d2[:, 0] - d1[:, 0] * d2[:, 2]) ** 2
                    + (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) ** 2)
    del d1, d2
    mean = float(areas.mean())
    ratio = float(areas.min() / mean) if mean > 0 else 0.0
    used = np.zeros(n, dtype=bool)
    used[Tc.ravel()] = True
    n_deg = int(np.count_nonzero(used & (vals == lev)))

    return LevelSetMesh(V0=V0, F0=F0, B_V=B_V, vertex_edge=vertex_edge, vertex_t=t,
                        face_tet=face_tet, edges0=edges0, edge_kind=edge_kind,
                        edge_triangle=edge_triangle, edge_tet=edge_tet,
                        n_degenerate=n_deg, min_area_ratio=ratio, level=lev,
                        _corner_data=corner_data)


def _crossing_parameter(fa, fb, lev, vals):
    r"""``t = (level - f_a) / (f_b - f_a)`` in ``[0, 1]``, never NaN.

    The endpoints are on opposite sides (one ``< level``, the other ``>= level``), so
    ``f_b != f_a``. Values near the float64 limit are scaled first so that the differences
    cannot overflow.
    """
    scale = max(float(np.abs(vals).max()), abs(lev))
    if scale > _OVERFLOW_SCALE:
        fa, fb, lev = fa / scale, fb / scale, lev / scale
    t = (lev - fa) / (fb - fa)
    return np.clip(t, 0.0, 1.0)


def _triangles(Vc, Ta, ca, active, eid, V0):
    """Triangles of the active tets (rows ``active`` of T, codes ``ca``), in tet order."""
    npos = _NPOS[ca]
    is_quad = npos == 2
    ntri = np.where(is_quad, 2, 1)
    first = np.concatenate([[0], np.cumsum(ntri)[:-1]])
    m0 = int(ntri.sum())
    F0 = np.empty((m0, 3), dtype=np.int64)
    face_tet = np.repeat(active, ntri)

    single = np.nonzero(~is_quad)[0]
    F0[first[single]] = np.take_along_axis(eid[single], _TRI[ca[single]], axis=1)

    quad = np.nonzero(is_quad)[0]
    if quad.size:
        q = np.take_along_axis(eid[quad], _QUAD[ca[quad]], axis=1)
        dA = ((V0[q[:, 0]] - V0[q[:, 2]]) ** 2).sum(axis=1)
        dB = ((V0[q[:, 1]] - V0[q[:, 3]]) ** 2).sum(axis=1)
        q = np.where((dA <= dB)[:, None], q, np.roll(q, -1, axis=1))
        F0[first[quad]] = q[:, [0, 1, 2]]
        F0[first[quad] + 1] = q[:, [0, 2, 3]]

    # flip the triangles of negatively oriented tets (tables are for positive volume)
    flip = np.repeat(tet_signed_volumes(Vc, Ta) < 0, ntri)
    F0[flip, 1], F0[flip, 2] = F0[flip, 2].copy(), F0[flip, 1].copy()
    return F0, face_tet


def _edges_and_incidences(F0, n0, face_tet):
    """Sorted unique edges of F0 (lexicographic) and the sorted unique (edge, tet)
    incidences ``(pe, pt)`` of its triangles' sides.

    One stable sort of the side keys does both: side ``j`` of triangle ``f`` sits at row
    ``3 f + j``, so within one edge the sorted sides stay in triangle order, which is tet
    order (``face_tet`` is nondecreasing); the incidences are then the runs of equal
    (edge, tet), with no second sort of (edge, tet) keys and no inverse of ``np.unique``.
    """
    a, b = F0.ravel(), F0[:, [1, 2, 0]].ravel()
    key = np.minimum(a, b) * n0 + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    sk = key[order]
    new = np.empty(len(sk), dtype=bool)
    new[:1] = True
    np.not_equal(sk[1:], sk[:-1], out=new[1:])
    ukeys = sk[new]
    edges0 = np.stack([ukeys // n0, ukeys % n0], axis=1)
    edge = np.cumsum(new) - 1
    tet = face_tet[order // 3]
    keep = new.copy()
    keep[1:] |= tet[1:] != tet[:-1]
    return edges0, edge[keep], tet[keep]


def _corner_interpolator(Tc, vertex_edge, t, edges0, edge_kind, edge_triangle, pe, pt, count,
                         k):
    """B_F from the (edge, tet) incidences ``(pe, pt)`` (sorted by edge, then tet).

    The midpoint of edge ``(u, w)`` is ``((1-t_u) V[a_u] + t_u V[b_u] + (1-t_w) V[a_w] +
    t_w V[b_w]) / 2``: these four weights are its barycentric coordinates in the ambient tet
    (kind 4: four distinct labels) or triangle (kind 3: the shared label's two weights are
    summed). Each incident tet gets them on its own corners, divided by the number of
    incident tets.
    """
    e0 = len(edges0)
    u, w = edges0[:, 0], edges0[:, 1]
    lab = np.concatenate([vertex_edge[u], vertex_edge[w]], axis=1)       # (e0, 4)
    wt = 0.5 * np.stack([1.0 - t[u], t[u], 1.0 - t[w], t[w]], axis=1)
    k3 = np.nonzero(edge_kind == 3)[0]
    if k3.size:
        # one column at a time (1-D passes; a (n, 4) reduction along its short axis is
        # several times slower): the weight of triangle label j sums the matching labels
        tri = edge_triangle[k3]
        L3, W3 = lab[k3], wt[k3]
        merged = np.zeros((len(k3), 4))
        for j in range(3):
            tj = tri[:, j]
            for c in range(4):
                merged[:, j] += np.where(L3[:, c] == tj, W3[:, c], 0.0)
        lab[k3, :3], lab[k3, 3] = tri, -1
        wt[k3] = merged
    L = lab[pe]
    W = wt[pe] / count[pe][:, None]
    Tt = Tc[pt]
    # local corner of each label in its tet: int8 arithmetic on the 4 comparisons (the
    # labels of a tet are distinct, so exactly one matches a valid label)
    eq0, eq1, eq2, eq3 = ((Tt[:, i:i + 1] == L) for i in range(4))
    loc = eq1.view(np.int8) + 2 * eq2.view(np.int8) + 3 * eq3.view(np.int8)
    valid = L >= 0
    if not (eq0 | eq1 | eq2 | eq3)[valid].all():  # pragma: no cover
        raise RuntimeError("internal error: a crossing edge is not in its tet")
    del eq0, eq1, eq2, eq3
    corner = (4 * pt[:, None] + loc)[valid]
    # 4 corners per incident tet for a kind-4 edge, 3 for kind 3
    nnz_row = count * np.where(edge_kind == 3, 3, 4)
    indptr = np.concatenate([[0], np.cumsum(nnz_row)])
    B = sp.csr_matrix((W[valid], corner, indptr), shape=(e0, 4 * k))
    B.has_sorted_indices = False
    B.sort_indices()
    return B
