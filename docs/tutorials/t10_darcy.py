r"""Tutorial 10: a mixed Poisson (Darcy) problem on a tet mesh with Whitney forms.

Darcy flow: a flux ``sigma = -grad p`` with ``div sigma = f`` in the unit cube and ``p = 0``
on its boundary. In exterior-calculus terms ``sigma`` is a 2-form (a flux through faces) and
``p`` a 3-form (a density per tet), and the mixed weak form is

    (sigma, tau) - (p, div tau) = 0     for every flux tau
    (div sigma, q)              = (f, q) for every q

(``p = 0`` on the boundary is natural here: it is the boundary term that vanishes). The
discrete spaces are the Whitney forms: ``sigma`` = one flux per face, ``div`` = the coboundary
``d_2`` (faces to tets: the integral of ``div sigma`` over each tet, up to the tet's
orientation sign), ``(sigma, tau) = tau^T M_2 sigma`` with ``M_2`` the Whitney mass matrix
(:func:`dec.metric.star` with ``kind="galerkin"``), ``p`` one value per tet. The saddle-point
system ``[[M_2, -B^T], [B, 0]] [sigma; p] = [0; F]`` (``B = S d_2``, ``S`` the orientation
signs, ``F`` = integral of ``f`` per tet) is solved with one sparse LU
(:func:`dec.solvers.lu_factor`).

With ``p = sin(pi x) sin(pi y) sin(pi z)`` (so ``f = 3 pi^2 p``), measured over five
refinements: the discrete divergence equals ``f`` in every tet to round-off (mass is
conserved exactly), and the pressure at the tet centroids converges at rate 2 (the known
superconvergence of the lowest-order Raviart-Thomas / P0 pair at centroids; the error of
the piecewise-constant pressure against ``p`` itself is O(h)).

Run: ``python docs/tutorials/t10_darcy.py``
"""

import numpy as np
import scipy.sparse as sp

from dec import SimplicialComplex
from dec import primitives as P
from dec.metric import star
from dec.solvers import lu_factor


def p_exact(X):
    return np.sin(np.pi * X[:, 0]) * np.sin(np.pi * X[:, 1]) * np.sin(np.pi * X[:, 2])


def solve(n):
    V, T = P.kuhn_grid((n, n, n))
    sc = SimplicialComplex(T, points=V)
    tets = sc.simplices(3)
    X = V[tets]
    vol = np.einsum("ij,ij->i", X[:, 1] - X[:, 0],
                    np.cross(X[:, 2] - X[:, 0], X[:, 3] - X[:, 0])) / 6.0
    S = sp.diags(np.sign(vol))                          # sorted tets: +-1 orientation
    B = (S @ sc.d(2)).tocsr()                          # integral of div over each tet
    M2 = star(sc, 2, "galerkin")                       # Whitney 2-form mass
    cent = X.mean(axis=1)
    F = 3 * np.pi ** 2 * p_exact(cent) * np.abs(vol)   # integral of f (one-point rule)
    K = sp.bmat([[M2, -B.T], [B, None]]).tocsc()
    rhs = np.concatenate([np.zeros(M2.shape[0]), F])
    sol = lu_factor(K).solve(rhs)
    p = sol[M2.shape[0]:]
    err = np.sqrt(np.sum(np.abs(vol) * (p - p_exact(cent)) ** 2))
    norm = np.sqrt(np.sum(np.abs(vol) * p_exact(cent) ** 2))
    # mass conservation holds exactly: the divergence of the discrete flux is f per tet
    residual = float(np.abs(B @ sol[:M2.shape[0]] - F).max() / np.abs(F).max())
    return 1.0 / n, err / norm, residual, len(tets)


rows = [solve(n) for n in (3, 4, 6, 8, 12)]
for h, e, r, k in rows:
    print(f"h = {h:.4f}, {k:6d} tets: relative L2 pressure error {e:.3e}, "
          f"|div sigma - f| {r:.1e}")
hs, es = np.array([r[0] for r in rows]), np.array([r[1] for r in rows])
rate = np.polyfit(np.log(hs), np.log(es), 1)[0]
print(f"pressure convergence rate {rate:.2f}")
assert 1.7 < rate < 2.3 and np.all(np.diff(es) < 0)
assert all(r[2] < 1e-10 for r in rows)
print("RESULT t10: Darcy with Whitney forms, exact mass balance, pressure rate 2")
