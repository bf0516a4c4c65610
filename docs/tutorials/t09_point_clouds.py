r"""Tutorial 9: topology and harmonic cochains of point clouds, through Rips complexes.

A point cloud has no triangles; a Vietoris-Rips complex adds a simplex for every set of
points that are pairwise closer than a scale ``r``
(:meth:`dec.SimplicialComplex.rips`, built by gudhi, filtration values kept). At a good
scale its Betti numbers are those of the shape the points were sampled from, and the Hodge
decomposition of any edge cochain (:func:`dec.hodge_decomposition`) has a harmonic part of
dimension ``b_1``: here one loop for a noisy circle, two for a torus (the flat Clifford torus
in R^4, sampled on a grid with noise).

The harmonic part is closed (``d h = 0`` on every triangle) and co-closed, and orthogonal to
the other two parts, at every scale.

Run: ``python docs/tutorials/t09_point_clouds.py``
"""

import numpy as np

from dec import SimplicialComplex, hodge_decomposition

rng = np.random.default_rng(0)
t = np.sort(rng.uniform(0, 2 * np.pi, 200))
circle = np.c_[np.cos(t), np.sin(t)] + 0.05 * rng.standard_normal((200, 2))
for r in (0.3, 0.5, 0.7):
    sc = SimplicialComplex.rips(circle, max_edge=r, max_dim=2)
    b = sc.betti_numbers()
    x = rng.standard_normal(sc.n_simplices(1))
    res = hodge_decomposition(sc, 1, x)
    h = res.report.harmonic_dim
    closed = float(np.abs(sc.d(1) @ res.harmonic).max())
    print(f"circle, r = {r}: {sc.counts} simplices, Betti {b[:2]}, harmonic dim {h}, "
          f"|d h| = {closed:.1e}, orthogonality {res.report.orthogonality_residual:.1e}")
    assert b[:2] == [1, 1] and h == 1 and res.report.passed
    assert closed < 1e-10 and res.report.orthogonality_residual < 1e-12

n = 22
u, v = (a.ravel() for a in np.meshgrid(np.linspace(0, 2 * np.pi, n, endpoint=False),
                                       np.linspace(0, 2 * np.pi, n, endpoint=False)))
torus = np.c_[np.cos(u), np.sin(u), np.cos(v), np.sin(v)] / np.sqrt(2)
torus += 0.01 * rng.standard_normal(torus.shape)
sc = SimplicialComplex.rips(torus, max_edge=0.45, max_dim=2)
res = hodge_decomposition(sc, 1, rng.standard_normal(sc.n_simplices(1)))
print(f"torus in R^4: {sc.counts} simplices, b0, b1 = {sc.betti_numbers()[:2]}, harmonic "
      f"dim {res.report.harmonic_dim} {res.report.certificate.status}")
assert sc.betti_numbers()[:2] == [1, 2] and res.report.harmonic_dim == 2
print("RESULT t09: Rips complexes: circle b1 = 1 at three scales, torus b1 = 2")
