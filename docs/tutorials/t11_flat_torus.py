r"""Tutorial 11: harmonic 1-cochains of a flat torus, and against the surface decomposition.

On the flat torus (the Clifford torus ``(cos u, sin u, cos v, sin v) / sqrt 2`` in R^4, a
product of two circles, isometric to a flat square) the harmonic 1-forms are ``du`` and
``dv``. Discretely (:func:`dec.hodge_decomposition`, ``k = 1``, barycentric star on a
regular triangulated grid; the circumcentric star is only semidefinite there, 0 on the
diagonals of right triangles, and is refused) the harmonic space is exactly the span of the
cochains
``du(e) = u_b - u_a`` and ``dv`` (differences wrapped to one period): the principal cosines
are 1 to round-off.

On the ordinary torus in R^3 (curved) the same generic decomposition of 1-cochains
(circumcentric star) and the explicit decomposition of face fields (:class:`hodge.Decomposer`)
give the same harmonic space, to round-off, at every resolution: the explicit harmonic field
of a cohomology class is the face field of a closed cochain ``w`` minus a gradient, its
divergence condition is ``G_V^T M_X L w = 0`` (``L`` the local-potential map), and on a
triangle mesh ``G_V^T M_X L = d_0^T star_1`` for the circumcentric star (the cotan formula):
the face fields integrated along the edges (:func:`hodge.primal.face_field_to_cochain`) are
the harmonic cochains.

Run: ``python docs/tutorials/t11_flat_torus.py``
"""

import numpy as np

from dec import CochainDecomposer, SimplicialComplex, hodge_decomposition
from dec import primitives as P
from hodge import Decomposer
from hodge.primal import face_field_to_cochain


def cosines(A, B, w):
    """Principal cosines of span A and span B in the inner product diag(w)."""
    def ortho(X):
        q, _ = np.linalg.qr(np.sqrt(w)[:, None] * X)
        return q
    return np.linalg.svd(ortho(A).T @ ortho(B), compute_uv=False)


# flat torus: the grid of P.torus's triangulation, embedded in R^4
n_u, n_v = 24, 24
V3, F = P.torus(n_major=n_u, n_minor=n_v)
u = np.repeat(np.arange(n_u) * 2 * np.pi / n_u, n_v)         # P.torus: vertex i * n_v + j
v = np.tile(np.arange(n_v) * 2 * np.pi / n_v, n_u)
V4 = np.c_[np.cos(u), np.sin(u), np.cos(v), np.sin(v)] / np.sqrt(2)
assert np.allclose(np.arctan2(V3[:, 1], V3[:, 0]) % (2 * np.pi), u % (2 * np.pi))
flat = SimplicialComplex(F, points=V4)
E = flat.simplices(1)


def wrapped(a):
    return (a[E[:, 1]] - a[E[:, 0]] + np.pi) % (2 * np.pi) - np.pi


res = hodge_decomposition(flat, 1, np.random.default_rng(0).standard_normal(len(E)),
                          star="barycentric")
assert res.report.passed and res.report.orthogonality_residual < 1e-12
dcp = CochainDecomposer(flat, 1, star="barycentric")
Hc = dcp.harmonic_basis()
w = dcp.inner_product.diagonal
c_flat = cosines(Hc, np.c_[wrapped(u), wrapped(v)], w)
print(f"flat torus: harmonic dim {Hc.shape[1]} (b1 = {dcp.betti['b_k']}), cosines with "
      f"du, dv: {', '.join(f'{c:.15f}' for c in c_flat)}")
assert Hc.shape[1] == 2 and np.all(c_flat > 1 - 1e-12)

# curved torus in R^3: generic 1-cochain decomposition vs the explicit face-field one
errs = []
for n in (8, 16, 32):
    V, F = P.torus(n_major=2 * n, n_minor=n, staggered=True)
    sc = SimplicialComplex(F, points=V)
    gen = CochainDecomposer(sc, 1, star="circumcentric")
    Hg = gen.harmonic_basis()
    ex = Decomposer(V, F)
    Hf = np.stack([face_field_to_cochain(ex, h) for h in ex.harmonic_basis()], axis=1)
    c = cosines(Hg, Hf, gen.inner_product.diagonal)
    errs.append(1 - c.min())
    print(f"torus n = {n:3d}: 1 - min cosine (generic cochains vs explicit fields) "
          f"{errs[-1]:.2e}")
assert max(errs) < 1e-10
print("RESULT t11: flat torus du, dv to round-off; curved torus: both decompositions agree")
