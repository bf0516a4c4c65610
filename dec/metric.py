r"""Metric operators of a simplicial complex embedded in :math:`\mathbb{R}^d`.

Volumes, centres, dual-cell volumes and Hodge stars :math:`\star_k` for a pure complex of
dimension ``n <= d`` with vertex coordinates (``SimplicialComplex(simplices, points=V)``).
Triangle meshes (``n = 2``) and tetrahedral meshes (``n = 3``) in :math:`\mathbb{R}^3` are the
main use, but every function is written for any ``n <= d``: numpy work is vectorised over the
simplices, Python loops run only over the few vertex patterns of one top simplex (its faces,
its flags of faces, its pairs of faces).

Conventions
-----------
* A k-cochain basis element is oriented by the sorted order of its vertices (as in
  :mod:`dec.complex`); the row order of every array is that of ``sc.simplices(k)``.
* Volumes are unsigned; a 0-simplex has volume 1, and so has the dual cell of a top simplex
  (a point).
* Dual cells are assembled from *flags* :math:`s_k \subset s_{k+1} \subset \dots \subset s_n`
  of faces inside each top simplex :math:`s_n`; a flag contributes the ``(n-k)``-simplex
  spanned by the centres :math:`c(s_k), \dots, c(s_n)`. Barycentric centres give positive
  volumes; circumcentres give *signed* volumes (see :func:`dual_volumes`).
* Stars come in three kinds (:data:`StarKind`): ``"barycentric"`` and ``"circumcentric"`` are
  diagonal (dual volume over primal volume); ``"galerkin"`` is the mass matrix of Whitney
  forms (sparse, symmetric positive definite, not diagonal).

Caching: a :class:`~dec.complex.SimplicialComplex` keeps what these functions compute (the
coordinate checks, volumes, dual volumes, stars, and the Laplacians of :mod:`dec.laplacian`),
keyed by the operator, the degree, the kind and the *value* of the coordinates (a SHA-256
digest of their bytes, so a new array with other values gives new results and an equal
array the cached ones); :data:`CACHED_POSITIONS` coordinate sets are kept per complex
(``sc.clear_cache()`` drops them). Every call returns a fresh copy, never the cached object:
changing a returned matrix or array in place cannot change a later result.
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections import OrderedDict
from typing import TYPE_CHECKING, Literal, get_args

import numpy as np
import scipy.sparse as sp

from dec._validate import as_complex, as_points

if TYPE_CHECKING:
    from dec.complex import SimplicialComplex

__all__ = [
    "CACHED_POSITIONS",
    "DEGENERACY_RTOL",
    "ZERO_RTOL",
    "StarKind",
    "barycenters",
    "circumcenters",
    "dual_volumes",
    "non_positive_star_entries",
    "star",
    "star_inverse",
    "volumes",
]

StarKind = Literal["barycentric", "circumcentric", "galerkin"]
"""Kind of Hodge star: two diagonal (dual/primal volume ratio) and the Whitney mass matrix."""

DualKind = Literal["barycentric", "circumcentric"]

_STAR_KINDS: tuple[str, ...] = get_args(StarKind)
_DIAGONAL_KINDS: tuple[str, ...] = get_args(DualKind)

DEGENERACY_RTOL = 1e-14
r"""A top simplex :math:`\tau` is degenerate when :math:`|\tau| \le 10^{-14}\,\bar\ell^{\,n}`.

:math:`\bar\ell` is the mean edge length of :math:`\tau` itself, so the test is scale
invariant and local (a mesh may mix tiny and large elements). A regular triangle has
:math:`|\tau|/\bar\ell^2 \approx 0.43`, a regular tetrahedron :math:`\approx 0.12`, a sliver
with an angle of :math:`10^{-6}` rad still :math:`\sim 10^{-7}`; a flat simplex with
representable coordinates comes out of the determinant / cross product / singular value
evaluation used here with :math:`|\tau| \lesssim n\,\varepsilon\,\bar\ell^{\,n}
\approx 10^{-15}\,\bar\ell^{\,n}`, well below the threshold.
"""

ZERO_RTOL = 1e-12
r"""A dual volume is treated as zero when :math:`|\star\sigma| \le 10^{-12}\,r(\sigma)`, where
:math:`r(\sigma) = \sum_{\text{flags}} \bar\ell_\tau^{\,n-k}/(n-k)!` is the size the dual
cell would have with unit-order heights (:math:`\bar\ell_\tau` the mean edge length of the top
simplex of the flag). Circumcentres that coincide in exact arithmetic (right angles, four
cocircular points) differ by :math:`\sim\varepsilon\,\bar\ell` after rounding, so such a dual
cell comes out as :math:`\sim 10^{-16} r(\sigma)`, not as an exact 0.
"""


# ----------------------------------------------------------------------------- validation
def _check_kind(kind, allowed: tuple[str, ...], what: str) -> str:
    if not isinstance(kind, str) or kind not in allowed:
        raise ValueError(f"unknown {what} kind {kind!r}; valid kinds: "
                         + ", ".join(repr(a) for a in allowed))
    return kind


def _check_degree(sc: SimplicialComplex, k) -> int:
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k <= sc.dim:
        raise ValueError(f"degree k must be an integer in [0, {sc.dim}], got {k!r}")
    return int(k)


# ----------------------------------------------------------------------------- cache
#: Coordinate sets whose operators a complex keeps (least recently used dropped first).
CACHED_POSITIONS = 2


def _digest(pts: np.ndarray) -> tuple:
    """Key of a coordinate array by value: shape and SHA-256 of its float64 bytes."""
    data = np.ascontiguousarray(pts, dtype=np.float64)
    return (data.shape, hashlib.sha256(memoryview(data).cast("B")).digest())


class _Metric:
    """The metric data of one complex under one set of coordinates, computed on demand.

    Every value (checked coordinates, top-simplex coordinates, volumes, dual volumes, stars,
    Laplacians) is stored in ``self.memo``, which is a bucket of the complex's cache
    (``sc._metric_cache``, keyed by the digest of the coordinates' values) when the complex
    has one, else a dict that lives for one call. Values in the memo are never handed out:
    the public functions return copies.
    """

    def __init__(self, sc: SimplicialComplex, points=None) -> None:
        as_complex(sc, "sc", need_points=points is None)
        self.sc = sc
        if points is None:
            pts = sc.points
        else:
            pts = as_points(points, "points")
            bound = int(sc.simplices(0)[-1, 0]) + 1
            if pts.shape[0] < bound:
                raise ValueError(
                    f"points has {pts.shape[0]} rows but the largest vertex label is "
                    f"{bound - 1}; give one coordinate row per vertex label (points[v] for "
                    "label v)")
        self.pts = pts
        cache = getattr(sc, "_metric_cache", None)
        if isinstance(cache, OrderedDict):
            key = _digest(pts)
            if key not in cache:
                cache[key] = {}
            cache.move_to_end(key)
            while len(cache) > CACHED_POSITIONS:
                cache.popitem(last=False)
            self.memo = cache[key]
        else:
            self.memo = {}
        self.n = sc.dim
        self._faces = None
        self._P: np.ndarray | None = None
        #: centres of the faces of the top simplices (and circumcentric heights), shared by
        #: the degrees of one call
        self.centres: dict[str, dict] = {}

    def get(self, key, make):
        if key not in self.memo:
            self.memo[key] = make()
        return self.memo[key]

    # -- geometry, checked once per coordinates
    def check(self) -> np.ndarray:
        """Check that the complex is pure, non-degenerate and embedded; return points."""
        if "checked" in self.memo:
            return self.pts
        sc, pts, n = self.sc, self.pts, self.n
        if n > pts.shape[1]:
            raise ValueError(f"the complex has dimension {n} but the points live in "
                             f"R^{pts.shape[1]}; an embedded {n}-simplex needs at least {n} "
                             "coordinates per vertex")
        if not sc.is_pure:
            for j in range(n):
                free = np.nonzero(sc.coface_count(j) == 0)[0]
                if free.size:
                    raise ValueError(
                        f"the complex is not pure: {j}-simplex "
                        f"{sc.simplices(j)[free[0]].tolist()} is in no {n}-simplex; metric "
                        "operators need every simplex to be a face of a top simplex (build "
                        "the complex from top simplices of one dimension)")
        if n > 0:
            vol = self.vol(n)
            ell = self.ell()
            bad = np.nonzero(~(vol > DEGENERACY_RTOL * ell ** n))[0]
            if bad.size:
                i = int(bad[0])
                top = sc.simplices(n)
                raise ValueError(
                    f"top simplex row {i} with vertices {top[i].tolist()} is degenerate: its "
                    f"{n}-volume {vol[i]:.3g} is <= {DEGENERACY_RTOL:g} * (mean edge length "
                    f"{ell[i]:.3g})^{n} ({bad.size} degenerate simplex(es)); remove or repair "
                    f"flat simplices before building metric operators")
        self.memo["checked"] = True
        return pts

    def top_points(self) -> np.ndarray:
        """(m, n+1, d) coordinates of the top simplices (sorted vertex order); kept for this
        call only (it is the largest array and cheap to gather again)."""
        if self._P is None:
            self._P = self.pts[self.sc.simplices(self.n)]
        return self._P

    def vol(self, k: int) -> np.ndarray:
        if k == self.n:
            return self.get(("vol", k), lambda: _simplex_volumes(self.top_points()))
        return self.get(("vol", k), lambda: _simplex_volumes(self.pts[self.sc.simplices(k)]))

    def ell(self) -> np.ndarray:
        return self.get("ell", lambda: _mean_edge_length(self.top_points()))

    def faces(self) -> _TopFaces:
        if self._faces is None:
            self._faces = _TopFaces(self.sc)
        return self._faces

    def dual(self, k: int, kind: str) -> np.ndarray:
        return self.get(("dual", k, kind), lambda: _dual(self, k, kind))

    def ref(self, k: int) -> np.ndarray:
        return self.get(("ref", k), lambda: _dual_reference(self, k))

    def star_values(self, k: int, kind: str) -> np.ndarray:
        return self.get(("star", k, kind), lambda: self.dual(k, kind) / self.vol(k))

    def star_inverse_values(self, k: int, kind: str) -> np.ndarray:
        def make():
            dual, ref = self.dual(k, kind), self.ref(k)
            zero = np.nonzero(np.abs(dual) <= ZERO_RTOL * ref)[0]
            if zero.size:
                i = int(zero[0])
                raise ValueError(
                    f"the {kind} Hodge star of degree {k} is not invertible: {k}-simplex {i} "
                    f"{self.sc.simplices(k)[i].tolist()} has a dual cell of volume "
                    f"{dual[i]:.3g}, zero to rounding (<= {ZERO_RTOL:g} * local size "
                    f"{ref[i]:.3g}); {zero.size} such simplex(es). The mesh is not "
                    "well-centred there (e.g. the hypotenuse of a right triangle); use "
                    "kind='barycentric' or improve the mesh (e.g. Delaunay flips)")
            return self.vol(k) / dual
        return self.get(("star_inverse", k, kind), make)

    def whitney(self, k: int) -> sp.csr_matrix:
        return self.get(("whitney", k), lambda: _whitney_mass(self, k))


def _copy(value):
    """A copy sharing no memory with a cached value (arrays, sparse matrices, tuples)."""
    if value is None:
        return None
    if isinstance(value, tuple):
        return tuple(_copy(v) for v in value)
    return value.copy()


# ----------------------------------------------------------------------------- kernels
def _simplex_volumes(P: np.ndarray) -> np.ndarray:
    """Unsigned volumes of simplices given by vertex coordinates ``P`` of shape (m, k+1, d)."""
    m, kp1, d = P.shape
    k = kp1 - 1
    if k == 0:
        return np.ones(m)
    if k == 1:
        return _norm(P[:, 1, :] - P[:, 0, :])
    if k == 2 and d == 3:
        return _norm(_cross(P[:, 1, :] - P[:, 0, :], P[:, 2, :] - P[:, 0, :])) / 2.0
    E = P[:, 1:, :] - P[:, :1, :]                         # (m, k, d) edge vectors
    if k == d:
        return np.abs(np.linalg.det(E)) / math.factorial(k)
    # sqrt(det E E^T) is the product of the singular values of E (no squared condition number)
    return np.prod(np.linalg.svd(E, compute_uv=False), axis=1) / math.factorial(k)


def _norm(x: np.ndarray) -> np.ndarray:
    """Euclidean norms of the rows of ``x`` (m, d): ``sqrt(x_0^2 + x_1^2 + ...)``, summed
    left to right (the order of ``np.linalg.norm(x, axis=1)``)."""
    s = x[:, 0] * x[:, 0]
    for i in range(1, x.shape[1]):
        s += x[:, i] * x[:, i]
    return np.sqrt(s)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of (m, 3) arrays (the products of ``np.cross``)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _mean_edge_length(P: np.ndarray) -> np.ndarray:
    """Mean edge length of simplices ``P`` (m, k+1, d); 1 for vertices."""
    kp1 = P.shape[1]
    if kp1 == 1:
        return np.ones(P.shape[0])
    pairs = list(itertools.combinations(range(kp1), 2))
    total = None
    for a, b in pairs:
        length = _norm(P[:, a, :] - P[:, b, :])
        total = length if total is None else total + length
    return total / len(pairs)


def _circumcentres(P: np.ndarray) -> np.ndarray:
    """Circumcentres (m, d) of simplices ``P`` (m, k+1, d), within their affine hulls."""
    if P.shape[1] == 1:
        return P[:, 0, :].copy()
    if P.shape[1] == 2:
        # the solve below gives a = (|e|^2/2)/|e|^2 = 0.5 exactly: c = p0 + e/2, same bits
        return P[:, 0, :] + 0.5 * (P[:, 1, :] - P[:, 0, :])
    E = P[:, 1:, :] - P[:, :1, :]                         # (m, k, d)
    G = E @ np.swapaxes(E, 1, 2)                          # (m, k, k) Gram matrix
    rhs = 0.5 * np.einsum("mii->mi", G)[..., None]        # |e_i|^2 / 2
    a = np.linalg.solve(G, rhs)[..., 0]                   # c = p0 + E^T a, (c-p0).e_i = |e_i|^2/2
    return P[:, 0, :] + np.einsum("mk,mkd->md", a, E)


class _TopFaces:
    """Global row index of every face (vertex subset) of the top simplices, computed lazily
    (from the complex's face tables when it has them, else by lookup)."""

    def __init__(self, sc: SimplicialComplex) -> None:
        self.sc = sc
        self.top = sc.simplices(sc.dim)
        self._idx: dict[tuple[int, ...], np.ndarray] = {}
        self._tables = getattr(sc, "_top_faces", None)

    def __call__(self, S: tuple[int, ...]) -> np.ndarray:
        if S not in self._idx:
            k = len(S) - 1
            if self._tables is not None:
                col = list(itertools.combinations(range(self.sc.dim + 1), k + 1)).index(S)
                self._idx[S] = self._tables(k)[:, col]
            else:
                self._idx[S] = self.sc.index(k, self.top[:, list(S)])
        return self._idx[S]


def _flags(n: int, k: int):
    """Flags of one top simplex from a k-face: ``(S0, chain, perm)``, chain ``S0 = s_k, ...,
    s_n`` of sorted local vertex tuples and perm the vertices added one by one."""
    for S0 in itertools.combinations(range(n + 1), k + 1):
        rest = [v for v in range(n + 1) if v not in S0]
        for perm in itertools.permutations(rest):
            chain = [S0]
            for v in perm:
                chain.append(tuple(sorted((*chain[-1], v))))
            yield S0, chain, perm


def _dual(g: _Metric, k: int, kind: str) -> np.ndarray:
    """Dual volumes of the k-simplices (see :func:`dual_volumes`)."""
    sc, n = g.sc, g.n
    nk = sc.n_simplices(k)
    if k == n:
        return np.ones(nk)
    faces = g.faces()
    P = g.top_points()
    m = len(P)
    cent = g.centres.setdefault(kind, {})

    def c(S: tuple[int, ...]) -> np.ndarray:
        # the centre of face S of every top simplex, from its own vertices in sorted order:
        # the operations of the centre of the face's own row (mean: sum left to right over
        # the vertices, then divide), without gathering the vertices
        if S not in cent:
            if len(S) == 1:
                cent[S] = P[:, S[0], :]
            elif kind == "circumcentric" and len(S) == 2:      # as _circumcentres does
                cent[S] = P[:, S[0], :] + 0.5 * (P[:, S[1], :] - P[:, S[0], :])
            elif kind == "circumcentric":
                cent[S] = _circumcentres(P if len(S) == n + 1 else P[:, list(S), :])
            else:
                total = P[:, S[0], :] + P[:, S[1], :]
                for v in S[2:]:
                    total += P[:, v, :]
                cent[S] = total / len(S)
        return cent[S]

    heights = g.centres.setdefault("heights", {})

    def height(S: tuple[int, ...], v: int) -> np.ndarray:
        # signed distance from cc(S) to cc(S + v), positive towards vertex v
        if (S, v) not in heights:
            c0 = c(S)
            diff = c(tuple(sorted((*S, v)))) - c0
            side = np.einsum("md,md->m", diff, P[:, v, :] - c0)
            heights[(S, v)] = np.sign(side) * _norm(diff)
        return heights[(S, v)]

    fact = math.factorial(n - k)
    dual = np.zeros(nk)
    if n == 2 and kind == "circumcentric":
        return _circumcentric_triangle_duals(g, k)
    if k == 0 and kind == "barycentric":
        # the n! flag simplices of a vertex in tau are n-simplices of the barycentric
        # subdivision, each of volume |tau| / (n+1)! exactly: |tau| / (n+1) per vertex
        share = g.vol(n) / (n + 1)
        for v in range(n + 1):
            dual += np.bincount(faces((v,)), weights=share, minlength=nk)
        return dual
    for S0, chain, perm in _flags(n, k):
        if kind == "circumcentric":
            contrib = np.ones(m)
            for S, v in zip(chain[:-1], perm, strict=True):
                contrib = contrib * height(S, v)
            contrib /= fact
        else:
            contrib = _volume_of([c(S) for S in chain])
        dual += np.bincount(faces(S0), weights=contrib, minlength=nk)
    return dual


def _circumcentric_triangle_duals(g: _Metric, k: int) -> np.ndarray:
    r"""Circumcentric dual volumes of a triangle mesh (``n = 2``, ``k = 0, 1``) in closed form.

    In triangle ``t`` the edge ``e`` opposite the angle :math:`\theta` has its midpoint at
    signed distance :math:`h = \tfrac{|e|}{2}\cot\theta` from the circumcentre (positive when
    the circumcentre is on the side of the opposite vertex), with
    :math:`\cot\theta = u\cdot v / (2|t|)` for the two edge vectors ``u, v`` at the vertex.
    The flags of :func:`dual_volumes` are then: ``[e, t]``, of signed length ``h``; ``[v, e, t]``,
    the orthoscheme of legs ``|e|/2`` and ``h``, of signed area ``|e|^2 \cot\theta / 8``. Equal
    to the flag sum with circumcentres and heights in exact arithmetic (rounding apart),
    without solving for the circumcentres.
    """
    sc = g.sc
    nk = sc.n_simplices(k)
    faces = g.faces()
    P = g.top_points()
    twice_area = 2.0 * g.vol(2)
    dual = np.zeros(nk)
    for i in range(3):                         # the angle at local vertex i
        j, l = (x for x in range(3) if x != i)
        u = P[:, j, :] - P[:, i, :]
        v = P[:, l, :] - P[:, i, :]
        cot = np.einsum("md,md->m", u, v) / twice_area
        e = P[:, l, :] - P[:, j, :]              # the edge opposite vertex i
        sq = np.einsum("md,md->m", e, e)
        if k == 1:
            dual += np.bincount(faces((j, l)), weights=0.5 * np.sqrt(sq) * cot, minlength=nk)
        else:
            area = sq * cot / 8.0                 # one orthoscheme at each end of the edge
            dual += np.bincount(faces((j,)), weights=area, minlength=nk)
            dual += np.bincount(faces((l,)), weights=area, minlength=nk)
    return dual


def _volume_of(corners: list[np.ndarray]) -> np.ndarray:
    """:func:`_simplex_volumes` of the simplices with vertex coordinates ``corners[i]`` (each
    (m, d)), the same operations without stacking them for a segment or a triangle in 3D."""
    if len(corners) == 2:
        return _norm(corners[1] - corners[0])
    if len(corners) == 3 and corners[0].shape[1] == 3:
        return _norm(_cross(corners[1] - corners[0], corners[2] - corners[0])) / 2.0
    return _simplex_volumes(np.stack(corners, axis=1))


def _dual_reference(g: _Metric, k: int) -> np.ndarray:
    """The reference size r(sigma) of :data:`ZERO_RTOL` for the k-simplices."""
    sc, n = g.sc, g.n
    nk = sc.n_simplices(k)
    if k == n:
        return np.ones(nk)
    faces = g.faces()
    scale = g.ell() ** (n - k) / math.factorial(n - k)
    ref = np.zeros(nk)
    for S0, _, _ in _flags(n, k):
        ref += np.bincount(faces(S0), weights=scale, minlength=nk)
    return ref


def _whitney_mass(g: _Metric, k: int) -> sp.csr_matrix:
    """Mass matrix of the Whitney k-forms (see :func:`star`, kind ``"galerkin"``)."""
    sc, n = g.sc, g.n
    faces = g.faces()
    P = g.top_points()                                    # (m, n+1, d)
    m = len(P)
    E = P[:, 1:, :] - P[:, :1, :]                         # (m, n, d)
    G = E @ np.swapaxes(E, 1, 2)
    grad = np.linalg.solve(G, E)                          # rows: grad lambda_1..lambda_n
    grad = np.concatenate([-grad.sum(axis=1, keepdims=True), grad], axis=1)
    Q = grad @ np.swapaxes(grad, 1, 2)                    # (m, n+1, n+1) grad.grad
    vol = g.vol(n)
    lam = vol / ((n + 1) * (n + 2))                       # int lambda_a lambda_b, a != b

    minors: dict[tuple[tuple[int, ...], tuple[int, ...]], np.ndarray] = {}

    def minor(I: tuple[int, ...], J: tuple[int, ...]) -> np.ndarray:
        # <d lambda_I, d lambda_J> = det[grad lambda_i . grad lambda_j]
        if not I:
            return np.ones(m)
        if (I, J) not in minors:
            if len(I) == 1:
                minors[(I, J)] = Q[:, I[0], J[0]]
            else:
                minors[(I, J)] = np.linalg.det(Q[:, np.array(I)[:, None], np.array(J)[None, :]])
        return minors[(I, J)]

    local = list(itertools.combinations(range(n + 1), k + 1))
    w = math.factorial(k) ** 2
    nk = sc.n_simplices(k)
    rows, cols, vals = [], [], []
    lam2 = lam * 2.0
    for a, A in enumerate(local):
        for B in local[a:]:
            entry = np.zeros(m)
            for i in range(k + 1):
                Ai = A[:i] + A[i + 1:]
                for j in range(k + 1):
                    Bj = B[:j] + B[j + 1:]
                    # (-1)^(i+j) * lab * minor, the sign applied as an exact add/subtract
                    term = (lam2 if A[i] == B[j] else lam) * minor(Ai, Bj)
                    if (i + j) % 2:
                        entry -= term
                    else:
                        entry += term
            entry *= w
            ia, ib = faces(A), faces(B)
            # each pair of k-simplices once, as (lower, higher) index: the sum over the top
            # simplices then runs in one order for both triangles, so the mirrored matrix is
            # exactly symmetric
            rows.append(np.minimum(ia, ib))
            cols.append(np.maximum(ia, ib))
            vals.append(entry)
    r, c, v = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    U = sp.csr_matrix((v, (r, c)), shape=(nk, nk))        # upper triangle with the diagonal
    L = sp.csr_matrix((U.data, U.indices, U.indptr), shape=(nk, nk)).T   # its mirror (CSC)
    D = U.diagonal()
    M = (U + L).tocsr()
    M.setdiag(D)
    M.sort_indices()
    return M


def _diag(values: np.ndarray) -> sp.csr_matrix:
    n = len(values)
    return sp.csr_matrix((np.array(values, dtype=np.float64), np.arange(n), np.arange(n + 1)),
                         shape=(n, n))


# ----------------------------------------------------------------------------- public API
def volumes(sc: SimplicialComplex, k: int, *, points=None) -> np.ndarray:
    r"""Unsigned volumes of the k-simplices.

    .. math::

        |\sigma| = \frac{1}{k!}\sqrt{\det G}, \qquad
        G_{ij} = (p_i - p_0)\cdot(p_j - p_0), \quad i, j = 1..k,

    for :math:`\sigma = [p_0, \dots, p_k]`; :math:`|\sigma| = 1` for a vertex. Evaluated as
    :math:`|\det E|/k!` (``k = d``), the cross product (``k = 2, d = 3``), the edge length
    (``k = 1``) or the product of the singular values of the edge matrix :math:`E` (otherwise),
    which are equal to the Gram formula and keep full relative accuracy for thin simplices.

    Parameters
    ----------
    sc : SimplicialComplex
        Pure, with ``points`` of shape ``(N, d)``, ``sc.dim <= d``.
    k : int
        Degree, ``0 <= k <= sc.dim``.
    points : (N, d) float array, optional
        Coordinates to use instead of ``sc.points`` (indexed by vertex label, as there).

    Returns
    -------
    (n_k,) float64 array, in the row order of ``sc.simplices(k)``.

    Raises
    ------
    ValueError
        No coordinates, a non-pure complex, ``sc.dim > d``, a degenerate top simplex (see
        :data:`DEGENERACY_RTOL`), or ``k`` out of range.
    """
    g = _Metric(sc, points)
    g.check()
    k = _check_degree(sc, k)
    return g.vol(k).copy()


def circumcenters(sc: SimplicialComplex, k: int, *, points=None) -> np.ndarray:
    r"""Circumcentres of the k-simplices (centre of the circumsphere within the affine hull).

    .. math::

        c = p_0 + \sum_{i=1}^k a_i (p_i - p_0), \qquad G a = \tfrac12 \operatorname{diag}(G),

    with :math:`G` the Gram matrix of the edge vectors :math:`p_i - p_0` (so that
    :math:`|c - p_i| = |c - p_0|` for every vertex). A vertex is its own circumcentre.

    Parameters
    ----------
    sc : SimplicialComplex
        Pure, with ``points`` of shape ``(N, d)``, ``sc.dim <= d``.
    k : int
        Degree, ``0 <= k <= sc.dim``.
    points : (N, d) float array, optional
        Coordinates to use instead of ``sc.points`` (indexed by vertex label, as there).

    Returns
    -------
    (n_k, d) float64 array, in the row order of ``sc.simplices(k)``.

    Raises
    ------
    ValueError
        As :func:`volumes`.
    """
    pts = _Metric(sc, points).check()
    k = _check_degree(sc, k)
    return _circumcentres(pts[sc.simplices(k)])


def barycenters(sc: SimplicialComplex, k: int, *, points=None) -> np.ndarray:
    r"""Barycentres of the k-simplices, :math:`b = \frac{1}{k+1}\sum_{i=0}^k p_i`.

    Parameters
    ----------
    sc : SimplicialComplex
        Pure, with ``points`` of shape ``(N, d)``, ``sc.dim <= d``.
    k : int
        Degree, ``0 <= k <= sc.dim``.
    points : (N, d) float array, optional
        Coordinates to use instead of ``sc.points`` (indexed by vertex label, as there).

    Returns
    -------
    (n_k, d) float64 array, in the row order of ``sc.simplices(k)``.

    Raises
    ------
    ValueError
        As :func:`volumes`.
    """
    pts = _Metric(sc, points).check()
    k = _check_degree(sc, k)
    return pts[sc.simplices(k)].mean(axis=1)


def dual_volumes(sc: SimplicialComplex, k: int, kind: DualKind = "barycentric", *,
                 points=None) -> np.ndarray:
    r"""Volumes of the ``(n-k)``-dimensional dual cells of the k-simplices.

    .. math::

        |\star\sigma| = \sum_{\tau \supset \sigma}\;
        \sum_{\sigma = s_k \subset s_{k+1} \subset \dots \subset s_n = \tau}
        \operatorname{vol}_{n-k}\,[c(s_k), c(s_{k+1}), \dots, c(s_n)],

    the sum over the top simplices :math:`\tau` containing :math:`\sigma` and over the
    :math:`(n-k)!` flags of faces from :math:`\sigma` to :math:`\tau`.

    * ``kind="barycentric"``: :math:`c` is the barycentre and each term is the unsigned
      volume :math:`\sqrt{\det G}/(n-k)!` of the flag simplex; every entry is positive.
    * ``kind="circumcentric"``: :math:`c` is the circumcentre. The flag simplex is then an
      orthoscheme (its edges :math:`c(s_{j+1}) - c(s_j)` are mutually orthogonal), and its
      signed volume is

      .. math::

          \frac{1}{(n-k)!}\prod_{j=k}^{n-1} h_j, \qquad
          h_j = \operatorname{sign}\big((c(s_{j+1}) - c(s_j))\cdot(v_j - c(s_j))\big)\,
          |c(s_{j+1}) - c(s_j)|,

      where :math:`v_j` is the vertex of :math:`s_{j+1}` not in :math:`s_j`: :math:`h_j > 0`
      when the circumcentre of :math:`s_{j+1}` lies on the same side of
      :math:`\operatorname{aff}(s_j)` as :math:`v_j`. The result is the signed
      (Voronoi-type) dual volume: **negative or zero entries occur when the mesh is not
      well-centred** (an obtuse angle, a right angle, a circumcentre outside its simplex).
      They are returned as computed, never clamped; rounding leaves exact zeros as
      :math:`\sim 10^{-16}` relative to the local size (see :data:`ZERO_RTOL`).

    For ``k = n`` the dual cell is a point and every entry is 1. Summed over the vertices
    (``k = 0``) both kinds give the total n-volume of the complex.

    Two sums are evaluated in closed form, equal to the flag sum in exact arithmetic: the
    barycentric vertex duals (each of the ``n!`` flag simplices of a vertex in :math:`\tau`
    has volume :math:`|\tau|/(n+1)!`, so a vertex gets :math:`|\tau|/(n+1)` from each top
    simplex), and the circumcentric duals of triangle meshes (the height from an edge's
    midpoint to the circumcentre is :math:`\tfrac{|e|}{2}\cot\theta`, :math:`\theta` the
    opposite angle; the cotangent formula). Results are cached on the complex (see the
    module notes) and returned as copies.

    Parameters
    ----------
    sc : SimplicialComplex
        Pure, with ``points`` of shape ``(N, d)``, ``sc.dim <= d``.
    k : int
        Degree, ``0 <= k <= sc.dim``.
    points : (N, d) float array, optional
        Coordinates to use instead of ``sc.points`` (indexed by vertex label, as there).
    kind : {"barycentric", "circumcentric"}
        Centres of the dual cells.

    Returns
    -------
    (n_k,) float64 array, in the row order of ``sc.simplices(k)``.

    Raises
    ------
    ValueError
        An unknown ``kind`` (the message lists the valid ones), or as :func:`volumes`.
    """
    kind = _check_kind(kind, _DIAGONAL_KINDS, "dual cell")
    g = _Metric(sc, points)
    g.check()
    k = _check_degree(sc, k)
    return g.dual(k, kind).copy()


def star(sc: SimplicialComplex, k: int, kind: StarKind = "barycentric", *,
         points=None) -> sp.csr_matrix:
    r"""Hodge star :math:`\star_k` of degree k (inner product of k-cochains).

    * ``"barycentric"`` and ``"circumcentric"``: the diagonal matrix

      .. math:: (\star_k)_{\sigma\sigma} = \frac{|\star\sigma|}{|\sigma|}

      of :func:`dual_volumes` over :func:`volumes`. Barycentric entries are positive.
      Circumcentric entries are signed: zero or negative where the mesh is not well-centred
      (no clamping, no epsilon; see :func:`non_positive_star_entries`). On triangle meshes
      :math:`d_0^T \star_1 d_0` (circumcentric) is the cotangent Laplacian; on tetrahedral
      meshes it is *not* the P1 stiffness matrix in general (they agree on a regular
      tetrahedron; edge (0, 1) of the unit corner tetrahedron has weight 1/4 against
      1/6), although it still annihilates linear functions at interior vertices. Use
      ``"galerkin"`` for the P1 stiffness in any dimension.
    * ``"galerkin"``: the mass matrix of the Whitney k-forms,

      .. math::

          (M_k)_{\sigma\rho} = \int W_\sigma \cdot W_\rho, \qquad
          W_\sigma = k! \sum_{i=0}^{k} (-1)^i \lambda_{\sigma_i}\,
          d\lambda_{\sigma_0}\wedge\dots\widehat{d\lambda_{\sigma_i}}\dots
          \wedge d\lambda_{\sigma_k},

      integrated exactly on each top simplex :math:`\tau` with
      :math:`\langle d\lambda_{a_1}\wedge\dots\wedge d\lambda_{a_k},
      d\lambda_{b_1}\wedge\dots\wedge d\lambda_{b_k}\rangle
      = \det[\nabla\lambda_{a_p}\cdot\nabla\lambda_{b_q}]_{p,q}` (constant on :math:`\tau`)
      and :math:`\int_\tau \lambda_a\lambda_b = |\tau|\,(1 + \delta_{ab})/((n+1)(n+2))`.
      Symmetric positive definite and sparse (nonzero where two k-simplices share a top
      simplex). :math:`M_0` is the P1 consistent mass matrix, :math:`M_n` is
      :math:`\operatorname{diag}(1/|\tau|)`, and :math:`d_0^T M_1 d_0` is the P1 stiffness
      matrix (:math:`dW_v` is a Whitney 1-form).

    Under a scaling of the coordinates by :math:`s`, every kind scales by :math:`s^{n-2k}`.

    Parameters
    ----------
    sc : SimplicialComplex
        Pure, with ``points`` of shape ``(N, d)``, ``sc.dim <= d``.
    k : int
        Degree, ``0 <= k <= sc.dim``.
    points : (N, d) float array, optional
        Coordinates to use instead of ``sc.points`` (indexed by vertex label, as there).
    kind : {"barycentric", "circumcentric", "galerkin"}

    Returns
    -------
    scipy.sparse.csr_matrix of shape ``(n_k, n_k)``, float64 (diagonal for the first two
    kinds, with every diagonal entry stored).

    Raises
    ------
    ValueError
        An unknown ``kind`` (the message lists the valid ones), or as :func:`volumes`.
    """
    kind = _check_kind(kind, _STAR_KINDS, "Hodge star")
    g = _Metric(sc, points)
    g.check()
    k = _check_degree(sc, k)
    if kind == "galerkin":
        return g.whitney(k).copy()
    return _diag(g.star_values(k, kind))


def star_inverse(sc: SimplicialComplex, k: int, kind: StarKind = "barycentric", *,
                 points=None) -> sp.csr_matrix:
    r"""Inverse of a diagonal Hodge star, :math:`(\star_k^{-1})_{\sigma\sigma} =
    |\sigma| / |\star\sigma|`.

    Parameters
    ----------
    sc : SimplicialComplex
        Pure, with ``points`` of shape ``(N, d)``, ``sc.dim <= d``.
    k : int
        Degree, ``0 <= k <= sc.dim``.
    points : (N, d) float array, optional
        Coordinates to use instead of ``sc.points`` (indexed by vertex label, as there).
    kind : {"barycentric", "circumcentric"}
        ``"galerkin"`` is refused (see Raises).

    Returns
    -------
    scipy.sparse.csr_matrix of shape ``(n_k, n_k)``, diagonal, float64.

    Raises
    ------
    ValueError
        ``kind="galerkin"``: the inverse of a Whitney mass matrix is dense; factor the mass
        matrix and solve with it instead (:func:`dec.solvers.spd_factor`). A dual volume that
        is zero to rounding (:math:`|\star\sigma| \le` :data:`ZERO_RTOL` :math:`\cdot
        r(\sigma)`, e.g. the hypotenuse of a right triangle under ``"circumcentric"``); the
        message names the first such simplex. An unknown ``kind``, or as :func:`volumes`.
    """
    kind = _check_kind(kind, _STAR_KINDS, "Hodge star")
    if kind == "galerkin":
        raise ValueError(
            "star_inverse is only defined for the diagonal stars ('barycentric', "
            "'circumcentric'): the inverse of the Whitney (galerkin) mass matrix is dense. "
            "Factor the mass matrix once and solve with it instead, e.g. "
            "dec.solvers.spd_factor(star(sc, k, 'galerkin')).solve(b)")
    g = _Metric(sc, points)
    g.check()
    k = _check_degree(sc, k)
    return _diag(g.star_inverse_values(k, kind))


def non_positive_star_entries(sc: SimplicialComplex, kind: StarKind = "circumcentric", *,
                              points=None) -> dict[int, int]:
    r"""Number of diagonal star entries that are not safely positive, per degree.

    Counts the k-simplices with :math:`|\star\sigma| \le` :data:`ZERO_RTOL`
    :math:`\cdot r(\sigma)` (zero to rounding) or :math:`|\star\sigma| < 0`. A count of 0 for
    degree k means that the mesh is well-centred enough for :math:`\star_k` (all entries
    positive); 0 for every k means the stars define inner products in every degree. The
    barycentric star always gives 0.

    Parameters
    ----------
    sc : SimplicialComplex
        Pure, with ``points`` of shape ``(N, d)``, ``sc.dim <= d``.
    kind : {"barycentric", "circumcentric"}
    points : (N, d) float array, optional
        Coordinates to use instead of ``sc.points`` (indexed by vertex label, as there).

    Returns
    -------
    dict ``{k: count}`` for ``k = 0..sc.dim``.

    Raises
    ------
    ValueError
        ``kind="galerkin"`` (not diagonal; the Whitney mass matrix is always positive
        definite), an unknown ``kind``, or as :func:`volumes`.
    """
    kind = _check_kind(kind, _STAR_KINDS, "Hodge star")
    if kind == "galerkin":
        raise ValueError("non_positive_star_entries counts diagonal entries of 'barycentric' or "
                         "'circumcentric' stars; the 'galerkin' (Whitney) mass matrix is not "
                         "diagonal and always positive definite")
    g = _Metric(sc, points)
    g.check()
    return {k: int(np.count_nonzero(g.dual(k, kind) <= ZERO_RTOL * g.ref(k)))
            for k in range(sc.dim + 1)}
