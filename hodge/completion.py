r"""Harmonic completion (report 2.5): the harmonic field through a few given tangent vectors.

With an :math:`M_T`-orthonormal harmonic basis :math:`h_1, \dots, h_{2g}` already computed
(:meth:`hodge.ImplicitDecomposer.harmonic_basis`), a field :math:`h = \sum_i c_i h_i` is fixed
by its values at a few points of :math:`S_0`: each tangent vector gives 2 equations (its two
components in the tangent plane), so ``g`` vectors give a :math:`2g \times 2g` solve and more
vectors a least-squares fit. On the torus (2g = 2) one vector determines the field.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from dec.geometry import TINY, tangent_frames
from hodge import implicit_operators as iop

__all__ = ["Completion", "harmonic_completion", "locate_tets"]

# a point is inside a tet when its barycentric coordinates are all >= -_INSIDE_TOL (slack for
# points on a face shared by two tets)
_INSIDE_TOL = 1e-9
# largest condition number of the 2p x 2g completion system taken as determining the field
_MAX_CONDITION = 1e12


@dataclass(frozen=True, eq=False)
class Completion:
    """``field`` ``(k, 3)`` on the band, ``coefficients`` ``(2g,)`` in the harmonic basis,
    ``tets`` containing the points, ``residual`` (relative misfit of the given vectors) and
    ``condition`` (of the ``2p x 2g`` system)."""

    field: np.ndarray
    coefficients: np.ndarray
    tets: np.ndarray
    residual: float
    condition: float


def locate_tets(V: np.ndarray, T: np.ndarray, points: np.ndarray, *, candidates: int = 16):
    """Index of a tet containing each point (barycentric coordinates >= -1e-9), searched among
    the ``candidates`` tets with the nearest centroids; raises ``ValueError`` for a point
    outside the band."""
    centroids = V[T].mean(axis=1)
    tree = cKDTree(centroids)
    kk = min(candidates, len(T))
    _, idx = tree.query(points, k=kk)
    idx = np.atleast_2d(idx).reshape(len(points), kk)
    grads = iop.tet_gradients(V, T[idx.reshape(-1)]).reshape(len(points), kk, 4, 3)
    p0 = V[T[idx, 0]]                                          # (p, kk, 3)
    lam = np.einsum("pkic,pkc->pki", grads[:, :, 1:], points[:, None, :] - p0)
    bary = np.concatenate([1 - lam.sum(axis=2, keepdims=True), lam], axis=2)
    inside = (bary >= -_INSIDE_TOL).all(axis=2)
    if not inside.any(axis=1).all():
        bad = int(np.nonzero(~inside.any(axis=1))[0][0])
        raise ValueError(f"point {bad} {points[bad].tolist()} is not inside the band")
    return idx[np.arange(len(points)), np.argmax(inside, axis=1)]


def harmonic_completion(decomposer, points, vectors) -> Completion:
    """The harmonic field whose values at ``points`` best match ``vectors``.

    Parameters
    ----------
    decomposer : hodge.ImplicitDecomposer
        Its harmonic basis is reused (computed once).
    points : (p, 3) float
        Points of the band (typically on :math:`S_0`), ``p >= g``.
    vectors : (p, 3) float
        Tangent vectors at those points (their normal components are ignored).

    Raises
    ------
    ValueError
        Wrong shapes, NaN, fewer than ``g`` vectors, genus 0, points outside the band, or a
        singular system (vectors that do not determine the field).
    """
    P = np.asarray(points, dtype=np.float64)
    U = np.asarray(vectors, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3 or U.shape != P.shape:
        raise ValueError(f"points and vectors must both be (p, 3), got {P.shape} and {U.shape}")
    if not (np.isfinite(P).all() and np.isfinite(U).all()):
        raise ValueError("points and vectors must be finite")
    g = decomposer.genus
    if g == 0:
        raise ValueError("genus 0: there is no harmonic field to complete")
    if len(P) < g:
        raise ValueError(f"need at least g = {g} vectors (2 equations each for 2g = {2 * g} "
                         f"unknowns), got {len(P)}")
    H = decomposer.harmonic_basis()                           # (2g, k, 3)
    tets = locate_tets(decomposer.V, decomposer.T, P)
    n = decomposer.normals[tets]
    frame = tangent_frames(n)                                 # (p, 2, 3)
    A = np.einsum("pjc,ipc->pji", frame, H[:, tets, :]).reshape(2 * len(P), 2 * g)
    b = np.einsum("pjc,pc->pj", frame, U).reshape(-1)
    cond = float(np.linalg.cond(A))
    if not np.isfinite(cond) or cond > _MAX_CONDITION:
        raise ValueError(f"the given vectors do not determine the harmonic field (condition "
                         f"number {cond:.2e}); give vectors at other points")
    c = np.linalg.lstsq(A, b, rcond=None)[0]
    res = float(np.linalg.norm(A @ c - b) / max(np.linalg.norm(b), TINY))
    field = np.tensordot(c, H, axes=1)
    return Completion(field=field, coefficients=c, tets=tets, residual=res, condition=cond)
