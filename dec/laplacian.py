r"""Hodge Laplacians of a simplicial complex embedded in :math:`\mathbb{R}^d`, in weak form.

The Hodge Laplacian of degree k acting on k-cochains is assembled in weak (stiffness) form

.. math::

    L_k = \underbrace{d_k^T \star_{k+1} d_k}_{\text{up}}
        + \underbrace{\star_k d_{k-1} \star_{k-1}^{-1} d_{k-1}^T \star_k}_{\text{down}},

with :math:`d_k` = ``sc.d(k)`` and the Hodge stars of :func:`dec.metric.star`. The strong form
is :math:`\star_k^{-1} L_k = \delta_{k+1} d_k + d_{k-1}\delta_k`. :math:`L_k` is symmetric;
with positive diagonal stars (always for ``"barycentric"``; for ``"circumcentric"`` on
well-centred meshes, see :func:`dec.metric.non_positive_star_entries`) it is positive
semidefinite, and by the discrete Hodge theorem

.. math:: \dim\ker L_k = \dim\ker d_k \cap \ker (d_{k-1}^T \star_k) = b_k,

the k-th Betti number over the reals (:math:`\ker L_k = \ker(\text{up}) \cap
\ker(\text{down})` because both parts are semidefinite, and the harmonic cochains represent
:math:`H^k(K;\mathbb{R})` one to one). ``sc.betti_numbers()`` counts over
:math:`\mathbb{Z}/2` by default; the two agree unless the homology has 2-torsion (e.g. a
non-orientable surface: compare with ``sc.betti_numbers(field=3)`` there).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from dec.metric import (
    _STAR_KINDS,
    StarKind,
    _check_degree,
    _check_kind,
    _copy,
    _Metric,
)

if TYPE_CHECKING:
    from dec.complex import SimplicialComplex

__all__ = ["laplacian", "laplacian_parts"]


def _symmetric(A) -> sp.csr_matrix:
    """(A + A^T)/2 as CSR: exact symmetry (the products differ from their transposes only by
    rounding, which ``a + b == b + a`` removes)."""
    A = sp.csr_matrix(A)
    S = ((A + A.T) * 0.5).tocsr()
    S.sort_indices()
    return S


def laplacian_parts(sc: SimplicialComplex, k: int, kind: StarKind = "barycentric", *,
                    points=None) -> tuple[sp.csr_matrix, sp.csr_matrix | None]:
    r"""The two parts of the weak Hodge Laplacian :math:`L_k` = ``up + down``.

    .. math::

        \text{up} = d_k^T \star_{k+1} d_k, \qquad
        \text{down} = \star_k d_{k-1} \star_{k-1}^{-1} d_{k-1}^T \star_k.

    ``up`` exists in every degree (for ``k = n`` it is the zero matrix, since ``sc.d(n)`` is
    the zero map); ``down`` is ``None`` for ``k = 0`` (there is no :math:`d_{-1}`). Both are
    symmetric, and positive semidefinite when the stars involved are positive.

    Parameters
    ----------
    sc : SimplicialComplex
        Pure, with ``points`` of shape ``(N, d)``, ``sc.dim <= d``, no degenerate top simplex.
    k : int
        Degree, ``0 <= k <= sc.dim``.
    kind : {"barycentric", "circumcentric", "galerkin"}
        Hodge star (:func:`dec.metric.star`). ``"galerkin"`` (Whitney mass matrices) is
        accepted only for ``k = 0``, where the down part is absent.
    points : (N, d) float array, optional
        Coordinates to use instead of ``sc.points`` (see :func:`dec.metric.star`).

    Returns
    -------
    up : scipy.sparse.csr_matrix, shape ``(n_k, n_k)``
    down : scipy.sparse.csr_matrix of shape ``(n_k, n_k)``, or None when ``k = 0``

    Raises
    ------
    ValueError
        ``kind="galerkin"`` with ``k > 0`` (the down part needs the inverse of the Whitney
        mass matrix :math:`M_{k-1}`, which is dense); a circumcentric :math:`\star_{k-1}`
        with a zero entry (not invertible; raised by :func:`dec.metric.star_inverse`); an
        unknown ``kind``; or any error of :func:`dec.metric.star`.
    """
    g, k, kind = _checked(sc, k, kind, points)
    return _copy(g.get(("laplacian_parts", k, kind), lambda: _assemble(g, k, kind)))


def _checked(sc, k, kind, points) -> tuple[_Metric, int, str]:
    """The checks of :func:`laplacian_parts`, in its order; the metric data of ``sc``."""
    kind = _check_kind(kind, _STAR_KINDS, "Hodge star")
    g = _Metric(sc, points)
    g.check()
    k = _check_degree(sc, k)
    if kind == "galerkin" and k > 0:
        raise ValueError(
            f"the galerkin Hodge Laplacian of degree {k} needs the inverse of the Whitney mass "
            f"matrix M_{k - 1} in its down part M_{k} d M_{k - 1}^-1 d^T M_{k}, and that inverse "
            "is dense; only k = 0 is assembled. For k > 0 use a diagonal star "
            "('barycentric' or 'circumcentric') or solve the mixed system with the factored "
            "mass matrix (dec.solvers.spd_factor(star(sc, k - 1, 'galerkin')))")
    return g, k, kind


def _assemble(g: _Metric, k: int, kind: str,
              sort: bool = True) -> tuple[sp.csr_matrix, sp.csr_matrix | None]:
    r"""Assemble up and down, exactly symmetric without averaging.

    With a diagonal star :math:`s` and the integer boundary matrices:

    * up :math:`= \partial_{k+1} S_{k+1} \partial_{k+1}^T`: entry :math:`(i, j)` is
      :math:`\sum_t (\pm s_t)`, a sum of exact products over the common cofaces ``t`` in
      increasing order, the same for :math:`(j, i)`;
    * down :math:`= S_k (\partial_k^T S_{k-1}^{-1} \partial_k) S_k`: the middle product is
      symmetric for the same reason, and row and column scaling multiply entry
      :math:`(i, j)` by :math:`s_i s_j`, a product that does not depend on the order.

    The Galerkin star (``k = 0`` only) is not diagonal: ``up`` is ``(A + A^T)/2``.
    """
    sc, n = g.sc, g.n
    nk = sc.n_simplices(k)
    if k < n:
        if kind == "galerkin":
            dk = sc.d(k)
            up = _symmetric(dk.T @ g.whitney(k + 1) @ dk)
        else:
            B = sc.boundary(k + 1)                     # (n_k, n_{k+1}) = d_k^T
            W = B.copy()
            W.data *= g.star_values(k + 1, kind)[W.indices]
            up = (W @ B.T.tocsr()).tocsr()
            if sort:
                up.sort_indices()
    else:
        up = sp.csr_matrix((nk, nk), dtype=np.float64)
    if k == 0:
        return up, None
    s = g.star_values(k, kind)
    B = sc.boundary(k)                                 # (n_{k-1}, n_k) = d_{k-1}^T
    W = B.T.tocsr()                                    # d_{k-1}, its columns scaled:
    W.data *= g.star_inverse_values(k - 1, kind)[W.indices]
    down = (W @ B).tocsr()
    if sort:
        down.sort_indices()
    scale = np.repeat(s, np.diff(down.indptr))         # s_i of every entry (i, j)
    scale *= s[down.indices]
    down.data *= scale
    return up, down


def laplacian(sc: SimplicialComplex, k: int, kind: StarKind = "barycentric", *,
              points=None) -> sp.csr_matrix:
    r"""Hodge Laplacian of degree k in weak (stiffness) form.

    .. math::

        L_k = d_k^T \star_{k+1} d_k + \star_k d_{k-1} \star_{k-1}^{-1} d_{k-1}^T \star_k,

    dropping the first term for ``k = n`` and the second for ``k = 0``. Symmetric (exactly:
    assembled as :math:`(A + A^T)/2`); positive semidefinite for ``"barycentric"`` and for
    ``"circumcentric"`` on well-centred meshes. For any positive diagonal star the kernel has
    dimension :math:`b_k` (Hodge theorem: the harmonic k-cochains represent the real
    cohomology :math:`H^k`). ``L_0`` has zero row sums; for a triangle mesh ``L_0`` with the
    circumcentric star is the cotangent Laplacian (``-igl.cotmatrix``), and with
    ``"galerkin"`` it is the P1 finite-element stiffness matrix for any ``n`` (for
    tetrahedra the circumcentric ``L_0`` differs from it in general).

    Parameters
    ----------
    sc : SimplicialComplex
        Pure, with ``points`` of shape ``(N, d)``, ``sc.dim <= d``, no degenerate top simplex.
    k : int
        Degree, ``0 <= k <= sc.dim``.
    kind : {"barycentric", "circumcentric", "galerkin"}
        Hodge star (:func:`dec.metric.star`); ``"galerkin"`` only for ``k = 0``.
    points : (N, d) float array, optional
        Coordinates to use instead of ``sc.points`` (see :func:`dec.metric.star`).

    Returns
    -------
    scipy.sparse.csr_matrix of shape ``(n_k, n_k)``, float64.

    Raises
    ------
    ValueError
        As :func:`laplacian_parts`.
    """
    g, k, kind = _checked(sc, k, kind, points)
    return g.get(("laplacian", k, kind), lambda: _sum(g, k, kind)).copy()


def _sum(g: _Metric, k: int, kind: str) -> sp.csr_matrix:
    if kind != "galerkin" and 0 < k < g.n:
        return _fused(g, k, kind)
    # one part only (k = 0: up, k = n: down), exactly as laplacian_parts makes it, from the
    # cache if laplacian_parts made it
    up, down = g.memo.get(("laplacian_parts", k, kind)) or _assemble(g, k, kind, sort=False)
    if down is None or up.nnz == 0:
        out = (up if down is None else down).copy()
        out.sort_indices()
        return out
    L = (up + down).tocsr()
    L.sort_indices()
    return L


def _fused(g: _Metric, k: int, kind: str) -> sp.csr_matrix:
    r"""``L_k`` (``0 < k < n``) for a diagonal star as one sparse product :math:`X \Sigma X^T`.

    :math:`X = [\,\partial_{k+1} |S_{k+1}|^{1/2} \;|\; S_k \partial_k^T |S_{k-1}^{-1}|^{1/2}\,]`
    (one row per k-simplex, one column per (k+1)- and per (k-1)-simplex) and
    :math:`\Sigma` the signs of the two stars, so that
    :math:`X \Sigma X^T = \partial_{k+1} S_{k+1} \partial_{k+1}^T
    + S_k \partial_k^T S_{k-1}^{-1} \partial_k S_k` = up + down. Entry ``(i, j)`` sums
    :math:`X_{im} (\sigma_m X_{jm})` over the common columns in increasing order, and
    :math:`a (\sigma b) = b (\sigma a)` exactly for :math:`\sigma = \pm 1`: the result is
    exactly symmetric, equal to up + down to rounding, with one product and no addition of
    two large matrices.
    """
    sc = g.sc
    s_up = g.star_values(k + 1, kind)
    up = sc.boundary(k + 1).copy()                     # (n_k, n_{k+1})
    up.data *= np.sqrt(np.abs(s_up))[up.indices]
    s = g.star_values(k, kind)
    w = g.star_inverse_values(k - 1, kind)
    down = sc.boundary(k).T.tocsr()                    # (n_k, n_{k-1})
    down.data *= np.sqrt(np.abs(w))[down.indices]
    down.data *= np.repeat(s, np.diff(down.indptr))
    X = sp.hstack([up, down], format="csr")
    X.sort_indices()
    sigma = np.concatenate([np.sign(s_up), np.sign(w)])
    Y = X.copy()
    Y.data *= sigma[Y.indices]
    L = (X @ Y.T.tocsr()).tocsr()
    L.sort_indices()
    return L
