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

Nothing is cached on the complex; every call recomputes from the coordinates.
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING, Literal, get_args

import numpy as np
import scipy.sparse as sp

from dec._validate import as_complex

if TYPE_CHECKING:
    from dec.complex import SimplicialComplex

__all__ = [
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


def _geometry(sc: SimplicialComplex) -> np.ndarray:
    """Check that ``sc`` is a pure, non-degenerate complex embedded in R^d; return points."""
    pts = as_complex(sc, "sc", need_points=True).points
    n = sc.dim
    if n > pts.shape[1]:
        raise ValueError(f"the complex has dimension {n} but the points live in R^{pts.shape[1]}; "
                         f"an embedded {n}-simplex needs at least {n} coordinates per vertex")
    if not sc.is_pure:
        for j in range(n):
            free = np.nonzero(sc.coface_count(j) == 0)[0]
            if free.size:
                raise ValueError(
                    f"the complex is not pure: {j}-simplex {sc.simplices(j)[free[0]].tolist()} "
                    f"is in no {n}-simplex; metric operators need every simplex to be a face of "
                    f"a top simplex (build the complex from top simplices of one dimension)")
    if n == 0:
        return pts
    top = sc.simplices(n)
    P = pts[top]
    vol = _simplex_volumes(P)
    ell = _mean_edge_length(P)
    bad = np.nonzero(~(vol > DEGENERACY_RTOL * ell ** n))[0]
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"top simplex row {i} with vertices {top[i].tolist()} is degenerate: its "
            f"{n}-volume {vol[i]:.3g} is <= {DEGENERACY_RTOL:g} * (mean edge length "
            f"{ell[i]:.3g})^{n} ({bad.size} degenerate simplex(es)); remove or repair "
            f"flat simplices before building metric operators")
    return pts


# ----------------------------------------------------------------------------- kernels
def _simplex_volumes(P: np.ndarray) -> np.ndarray:
    """Unsigned volumes of simplices given by vertex coordinates ``P`` of shape (m, k+1, d)."""
    m, kp1, d = P.shape
    k = kp1 - 1
    if k == 0:
        return np.ones(m)
    E = P[:, 1:, :] - P[:, :1, :]                         # (m, k, d) edge vectors
    if k == 1:
        return np.linalg.norm(E[:, 0, :], axis=1)
    if k == d:
        return np.abs(np.linalg.det(E)) / math.factorial(k)
    if k == 2 and d == 3:
        return np.linalg.norm(np.cross(E[:, 0, :], E[:, 1, :]), axis=1) / 2.0
    # sqrt(det E E^T) is the product of the singular values of E (no squared condition number)
    return np.prod(np.linalg.svd(E, compute_uv=False), axis=1) / math.factorial(k)


def _mean_edge_length(P: np.ndarray) -> np.ndarray:
    """Mean edge length of simplices ``P`` (m, k+1, d); 1 for vertices."""
    kp1 = P.shape[1]
    if kp1 == 1:
        return np.ones(P.shape[0])
    pairs = list(itertools.combinations(range(kp1), 2))
    a = [i for i, _ in pairs]
    b = [j for _, j in pairs]
    return np.linalg.norm(P[:, a, :] - P[:, b, :], axis=2).mean(axis=1)


def _circumcentres(P: np.ndarray) -> np.ndarray:
    """Circumcentres (m, d) of simplices ``P`` (m, k+1, d), within their affine hulls."""
    if P.shape[1] == 1:
        return P[:, 0, :].copy()
    E = P[:, 1:, :] - P[:, :1, :]                         # (m, k, d)
    G = E @ np.swapaxes(E, 1, 2)                          # (m, k, k) Gram matrix
    rhs = 0.5 * np.einsum("mii->mi", G)[..., None]        # |e_i|^2 / 2
    a = np.linalg.solve(G, rhs)[..., 0]                   # c = p0 + E^T a, (c-p0).e_i = |e_i|^2/2
    return P[:, 0, :] + np.einsum("mk,mkd->md", a, E)


class _TopFaces:
    """Global row index of every face (vertex subset) of the top simplices, computed lazily."""

    def __init__(self, sc: SimplicialComplex) -> None:
        self.sc = sc
        self.top = sc.simplices(sc.dim)
        self._idx: dict[tuple[int, ...], np.ndarray] = {}

    def __call__(self, S: tuple[int, ...]) -> np.ndarray:
        if S not in self._idx:
            self._idx[S] = self.sc.index(len(S) - 1, self.top[:, list(S)])
        return self._idx[S]


def _dual(sc: SimplicialComplex, pts: np.ndarray, k: int,
          kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Dual volumes of the k-simplices and the reference size r(sigma) of ZERO_RTOL."""
    n = sc.dim
    nk = sc.n_simplices(k)
    if k == n:
        return np.ones(nk), np.ones(nk)
    faces = _TopFaces(sc)
    top = faces.top
    m = len(top)
    centre = _circumcentres if kind == "circumcentric" else (lambda P: P.mean(axis=1))
    cent = {j: centre(pts[sc.simplices(j)]) for j in range(k, n + 1)}

    def c(S: tuple[int, ...]) -> np.ndarray:
        return cent[len(S) - 1][faces(S)]

    heights: dict[tuple[tuple[int, ...], int], np.ndarray] = {}

    def height(S: tuple[int, ...], v: int) -> np.ndarray:
        # signed distance from cc(S) to cc(S + v), positive towards vertex v
        if (S, v) not in heights:
            c0 = c(S)
            diff = c(tuple(sorted((*S, v)))) - c0
            side = np.einsum("md,md->m", diff, pts[top[:, v]] - c0)
            heights[(S, v)] = np.sign(side) * np.linalg.norm(diff, axis=1)
        return heights[(S, v)]

    fact = math.factorial(n - k)
    scale = _mean_edge_length(pts[top]) ** (n - k) / fact
    dual = np.zeros(nk)
    ref = np.zeros(nk)
    for S0 in itertools.combinations(range(n + 1), k + 1):
        idx0 = faces(S0)
        rest = [v for v in range(n + 1) if v not in S0]
        for perm in itertools.permutations(rest):
            chain = [S0]
            for v in perm:
                chain.append(tuple(sorted((*chain[-1], v))))
            if kind == "circumcentric":
                contrib = np.ones(m)
                for S, v in zip(chain[:-1], perm, strict=True):
                    contrib = contrib * height(S, v)
                contrib /= fact
            else:
                contrib = _simplex_volumes(np.stack([c(S) for S in chain], axis=1))
            dual += np.bincount(idx0, weights=contrib, minlength=nk)
            ref += np.bincount(idx0, weights=scale, minlength=nk)
    return dual, ref


def _whitney_mass(sc: SimplicialComplex, pts: np.ndarray, k: int) -> sp.csr_matrix:
    """Mass matrix of the Whitney k-forms (see :func:`star`, kind ``"galerkin"``)."""
    n = sc.dim
    faces = _TopFaces(sc)
    P = pts[faces.top]                                    # (m, n+1, d)
    m = len(P)
    E = P[:, 1:, :] - P[:, :1, :]                         # (m, n, d)
    G = E @ np.swapaxes(E, 1, 2)
    grad = np.linalg.solve(G, E)                          # rows: grad lambda_1..lambda_n
    grad = np.concatenate([-grad.sum(axis=1, keepdims=True), grad], axis=1)
    Q = grad @ np.swapaxes(grad, 1, 2)                    # (m, n+1, n+1) grad.grad
    vol = _simplex_volumes(P)
    lam = vol / ((n + 1) * (n + 2))                       # int lambda_a lambda_b, a != b

    minors: dict[tuple[tuple[int, ...], tuple[int, ...]], np.ndarray] = {}

    def minor(I: tuple[int, ...], J: tuple[int, ...]) -> np.ndarray:
        # <d lambda_I, d lambda_J> = det[grad lambda_i . grad lambda_j]
        if not I:
            return np.ones(m)
        if (I, J) not in minors:
            minors[(I, J)] = np.linalg.det(Q[:, np.array(I)[:, None], np.array(J)[None, :]])
        return minors[(I, J)]

    local = list(itertools.combinations(range(n + 1), k + 1))
    w = math.factorial(k) ** 2
    rows, cols, vals = [], [], []
    for a, A in enumerate(local):
        for B in local[a:]:
            entry = np.zeros(m)
            for i in range(k + 1):
                Ai = A[:i] + A[i + 1:]
                for j in range(k + 1):
                    Bj = B[:j] + B[j + 1:]
                    lab = lam * (2.0 if A[i] == B[j] else 1.0)
                    entry += (-1.0) ** (i + j) * lab * minor(Ai, Bj)
            entry *= w
            ia, ib = faces(A), faces(B)
            rows.append(ia)
            cols.append(ib)
            vals.append(entry)
            if B != A:
                rows.append(ib)
                cols.append(ia)
                vals.append(entry)
    nk = sc.n_simplices(k)
    M = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(nk, nk)).tocsr()
    # the sums over top simplices run in different orders for (s, r) and (r, s)
    M = ((M + M.T) * 0.5).tocsr()
    M.sort_indices()
    return M


def _diag(values: np.ndarray) -> sp.csr_matrix:
    n = len(values)
    i = np.arange(n)
    return sp.csr_matrix((values, (i, i)), shape=(n, n))


# ----------------------------------------------------------------------------- public API
def volumes(sc: SimplicialComplex, k: int) -> np.ndarray:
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

    Returns
    -------
    (n_k,) float64 array, in the row order of ``sc.simplices(k)``.

    Raises
    ------
    ValueError
        No coordinates, a non-pure complex, ``sc.dim > d``, a degenerate top simplex (see
        :data:`DEGENERACY_RTOL`), or ``k`` out of range.
    """
    pts = _geometry(sc)
    k = _check_degree(sc, k)
    return _simplex_volumes(pts[sc.simplices(k)])


def circumcenters(sc: SimplicialComplex, k: int) -> np.ndarray:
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

    Returns
    -------
    (n_k, d) float64 array, in the row order of ``sc.simplices(k)``.

    Raises
    ------
    ValueError
        As :func:`volumes`.
    """
    pts = _geometry(sc)
    k = _check_degree(sc, k)
    return _circumcentres(pts[sc.simplices(k)])


def barycenters(sc: SimplicialComplex, k: int) -> np.ndarray:
    r"""Barycentres of the k-simplices, :math:`b = \frac{1}{k+1}\sum_{i=0}^k p_i`.

    Parameters
    ----------
    sc : SimplicialComplex
        Pure, with ``points`` of shape ``(N, d)``, ``sc.dim <= d``.
    k : int
        Degree, ``0 <= k <= sc.dim``.

    Returns
    -------
    (n_k, d) float64 array, in the row order of ``sc.simplices(k)``.

    Raises
    ------
    ValueError
        As :func:`volumes`.
    """
    pts = _geometry(sc)
    k = _check_degree(sc, k)
    return pts[sc.simplices(k)].mean(axis=1)


def dual_volumes(sc: SimplicialComplex, k: int, kind: DualKind = "barycentric") -> np.ndarray:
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

    Parameters
    ----------
    sc : SimplicialComplex
        Pure, with ``points`` of shape ``(N, d)``, ``sc.dim <= d``.
    k : int
        Degree, ``0 <= k <= sc.dim``.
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
    pts = _geometry(sc)
    k = _check_degree(sc, k)
    return _dual(sc, pts, k, kind)[0]


def star(sc: SimplicialComplex, k: int, kind: StarKind = "barycentric") -> sp.csr_matrix:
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
    pts = _geometry(sc)
    k = _check_degree(sc, k)
    if kind == "galerkin":
        return _whitney_mass(sc, pts, k)
    dual, _ = _dual(sc, pts, k, kind)
    return _diag(dual / _simplex_volumes(pts[sc.simplices(k)]))


def star_inverse(sc: SimplicialComplex, k: int,
                 kind: StarKind = "barycentric") -> sp.csr_matrix:
    r"""Inverse of a diagonal Hodge star, :math:`(\star_k^{-1})_{\sigma\sigma} =
    |\sigma| / |\star\sigma|`.

    Parameters
    ----------
    sc : SimplicialComplex
        Pure, with ``points`` of shape ``(N, d)``, ``sc.dim <= d``.
    k : int
        Degree, ``0 <= k <= sc.dim``.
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
    pts = _geometry(sc)
    k = _check_degree(sc, k)
    dual, ref = _dual(sc, pts, k, kind)
    zero = np.nonzero(np.abs(dual) <= ZERO_RTOL * ref)[0]
    if zero.size:
        i = int(zero[0])
        raise ValueError(
            f"the {kind} Hodge star of degree {k} is not invertible: {k}-simplex {i} "
            f"{sc.simplices(k)[i].tolist()} has a dual cell of volume {dual[i]:.3g}, zero to "
            f"rounding (<= {ZERO_RTOL:g} * local size {ref[i]:.3g}); {zero.size} such "
            f"simplex(es). The mesh is not well-centred there (e.g. the hypotenuse of a right "
            f"triangle); use kind='barycentric' or improve the mesh (e.g. Delaunay flips)")
    return _diag(_simplex_volumes(pts[sc.simplices(k)]) / dual)


def non_positive_star_entries(sc: SimplicialComplex,
                              kind: StarKind = "circumcentric") -> dict[int, int]:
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
    pts = _geometry(sc)
    out = {}
    for k in range(sc.dim + 1):
        dual, ref = _dual(sc, pts, k, kind)
        out[k] = int(np.count_nonzero(dual <= ZERO_RTOL * ref))
    return out
