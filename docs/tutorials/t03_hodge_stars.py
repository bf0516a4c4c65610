r"""Tutorial 3: Hodge stars, Laplacians, and the discrete Hodge theorem.

The coboundary ``d`` is purely combinatorial; lengths, areas and angles enter through the *Hodge
star* ``star_k``, a matrix that turns a primal k-cochain into the dual (n-k)-cochain and so
defines the inner product ``<a, b> = a^T star_k b``. ``dec.metric.star(sc, k, kind)`` offers

* ``"barycentric"``: diagonal, ``|dual cell| / |simplex|`` with barycentric dual cells (always
  positive);
* ``"circumcentric"``: diagonal, with circumcentric (Voronoi) dual cells; *signed* (negative
  where a circumcentre falls outside its triangle, zero on the hypotenuse of a right angle), so
  it needs a well-centred mesh for positivity and for ``star_inverse``;
* ``"galerkin"``: the Whitney-form mass matrix, sparse, symmetric positive definite, not diagonal.

The weak Hodge Laplacian

    L_k = d_k^T star_{k+1} d_k  +  star_k d_{k-1} star_{k-1}^{-1} d_{k-1}^T star_k

is symmetric positive semidefinite, and the discrete Hodge theorem says ``dim ker L_k = b_k``:
harmonic k-cochains are as many as k-dimensional holes, whatever the (positive) star. We count
the zero eigenvalues with dense ``eigvalsh`` on small meshes. On triangles, circumcentric and
Galerkin give the same ``L_0``: the cotan Laplacian.

Run: ``python docs/tutorials/t03_hodge_stars.py``
"""

import numpy as np

from dec import SimplicialComplex, laplacian, non_positive_star_entries, star
from dec import primitives as P


def kernel_dim(L) -> int:
    ev = np.linalg.eigvalsh(L.toarray())
    return int((np.abs(ev) < 1e-9 * np.abs(ev).max()).sum())


meshes = {
    "icosphere(1)": P.icosphere(1),
    "staggered torus 12 x 6": P.torus(n_major=12, n_minor=6, staggered=True),
    "genus-2 surface": P.genus_surface(2, resolution=1),
}
for name, (V, F) in meshes.items():
    sc = SimplicialComplex(F, points=V)
    betti = sc.betti_numbers()
    print(f"{name}: V, E, F = {sc.counts}, Betti {betti}, "
          f"non-positive circumcentric entries {non_positive_star_entries(sc)}")
    well_centred = not any(non_positive_star_entries(sc).values())
    for kind in ("barycentric", "circumcentric"):
        if kind == "circumcentric" and not well_centred:
            print(f"  {kind:13}  skipped: signed entries, L_k would not be semidefinite")
            continue
        S1 = star(sc, 1, kind).diagonal()
        dims = [kernel_dim(laplacian(sc, k, kind)) for k in range(3)]
        print(f"  {kind:13}  star_1 diagonal in [{S1.min():.3f}, {S1.max():.3f}]   "
              f"dim ker L_0, L_1, L_2 = {dims}")
        assert dims == betti, (name, kind, dims, betti)
    M1 = star(sc, 1, "galerkin")
    off = M1.nnz - np.count_nonzero(M1.diagonal())
    lam_min = np.linalg.eigvalsh(M1.toarray()).min()
    dim0 = kernel_dim(laplacian(sc, 0, "galerkin"))
    print(f"  galerkin       star_1: {M1.nnz} nonzeros ({off} off the diagonal), "
          f"smallest eigenvalue {lam_min:.3f} > 0;  dim ker L_0 = {dim0}")
    assert lam_min > 0 and off > 0 and dim0 == betti[0]
    diff = abs(laplacian(sc, 0, "circumcentric") - laplacian(sc, 0, "galerkin")).max()
    print(f"  max |L_0(circumcentric) - L_0(galerkin)| = {diff:.1e}  (both the cotan Laplacian)")
    assert diff < 1e-12

# the plain grid torus has right angles: circumcentric dual edges of length 0 on the diagonals
V, F = P.torus(n_major=12, n_minor=6)
sc = SimplicialComplex(F, points=V)
zero = non_positive_star_entries(sc)[1]
print(f"plain grid torus: {zero} circumcentric star_1 entries <= 0 (one per quad diagonal)")
assert zero == 72
try:                                   # L_2's down term needs star_1^{-1}
    laplacian(sc, 2, "circumcentric")
except ValueError as exc:
    print("  L_2 circumcentric refuses:", str(exc).split(":")[0])
else:
    raise AssertionError("expected a ValueError: star_1 is not invertible")
dims = [kernel_dim(laplacian(sc, k, "barycentric")) for k in range(3)]
print(f"  barycentric still works: dim ker L_0, L_1, L_2 = {dims}")
assert dims == [1, 2, 1]
print("RESULT t03: dim ker L_k = b_k for every positive star")
