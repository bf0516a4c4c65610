r"""Tutorial 1: the coboundary squares to zero, exactly.

In discrete exterior calculus a k-form is a *cochain*: one number per oriented k-simplex. The
exterior derivative is the transpose of the boundary matrix, ``d_k = boundary(k+1).T``: the
value of ``d omega`` on a (k+1)-simplex is the sum of ``omega`` over its boundary faces, with
signs. Stokes' theorem holds by construction, and ``d o d = 0`` becomes "the boundary of a
boundary is empty": every (k-1)-face of a (k+1)-simplex is reached along two k-faces, with
opposite signs. The matrices hold small integers (stored as float64), so the product is *exactly*
zero, not just zero to round-off.

We look at the single tetrahedron ``[0, 1, 2, 3]``: 4 vertices, 6 edges, 4 triangles, 1 tet.

Run: ``python docs/tutorials/t01_dd_zero.py``
"""

import numpy as np

from dec import Cochain, SimplicialComplex
from dec import primitives as P

V, T = P.single_tet()
sc = SimplicialComplex(T, points=V)
print("counts (vertices, edges, triangles, tets):", sc.counts)
assert sc.counts == (4, 6, 4, 1)

# boundary(k) is (n_{k-1}, n_k): column sigma holds (-1)^i at the face "sigma without v_i"
for k in (1, 2, 3):
    B = sc.boundary(k).toarray()
    print(f"boundary({k}), rows = {k - 1}-simplices, columns = {k}-simplices:")
    print(B.astype(int))
    assert set(np.unique(B)) <= {-1.0, 0.0, 1.0}

# the boundary of a boundary: exactly zero (integer arithmetic in floating point)
for k in (1, 2):
    P_k = (sc.boundary(k) @ sc.boundary(k + 1)).toarray()
    print(f"max |boundary({k}) @ boundary({k + 1})| = {np.abs(P_k).max()}")
    assert np.all(P_k == 0.0)

# the same statement for the coboundary d_k = boundary(k+1).T
for k in (0, 1):
    DD = (sc.d(k + 1) @ sc.d(k)).toarray()
    print(f"max |d({k + 1}) @ d({k})| = {np.abs(DD).max()}")
    assert np.all(DD == 0.0)

# on a cochain: d of a vertex function f is f[b] - f[a] on the edge (a, b), a < b
f = Cochain(sc, 0, [0.0, 1.0, 3.0, 7.0])
df = f.d()
print("edges:", sc.simplices(1).tolist())
print("d f =", df.values.tolist())
assert df.values.tolist() == [1.0, 3.0, 7.0, 2.0, 6.0, 4.0]
ddf = df.d()
print("d d f =", ddf.values.tolist())
assert np.all(ddf.values == 0.0)

# and on a bigger complex (a torus with 1024 triangles): the matrix d1 @ d0 has no stored
# entry at all; applied to an integer-valued vertex function the result is exactly 0 too
# (with random floats it would be round-off, ~1e-16: the sums are then not exact)
Vt, Ft = P.torus(n_major=32, n_minor=16)
st = SimplicialComplex(Ft, points=Vt)
DD = st.d(1) @ st.d(0)
f_int = np.random.default_rng(0).integers(-1000, 1000, st.n_simplices(0)).astype(float)
dd = st.d(1) @ (st.d(0) @ f_int)
print(f"torus {st.counts}: nnz(d1 @ d0) = {DD.nnz}, max |d1 d0 f| = {np.abs(dd).max()}")
assert DD.nnz == 0 and np.all(dd == 0.0)
print("RESULT t01: d o d = 0 exactly")
