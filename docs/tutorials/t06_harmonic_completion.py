r"""Tutorial 6: harmonic completion -- one vector determines a harmonic field on the torus.

Harmonic fields are rigid: on a closed surface of genus g they form a space of dimension
``2g`` only, so a harmonic field is fixed by ``2g`` numbers. A tangent vector at one point gives
two of them (its two components in the tangent plane), hence ``g`` vectors are enough:
on the torus (g = 1) a single arrow at a single point determines the whole field.
:func:`hodge.harmonic_completion` (report 2.5) solves that small ``2p x 2g`` system in the
``M_T``-orthonormal harmonic basis of an :class:`hodge.ImplicitDecomposer` (least squares when
more than ``g`` vectors are given).

We decompose a random field on the band of the torus level set, read its harmonic part at one
point of the level set, and complete the field from that one vector.

Run: ``python docs/tutorials/t06_harmonic_completion.py``
"""

import numpy as np

import meshing
from hodge import ImplicitDecomposer, harmonic_completion
from meshing import shapes

band = meshing.tet_band(shapes.torus())
dcp = ImplicitDecomposer(band)
print(band, "genus", dcp.genus)
assert dcp.genus == 1

v = np.random.default_rng(1).standard_normal((len(band.T), 3))
h = dcp.decompose(v).harmonic                     # the harmonic part, (k, 3) on the band

# one point of S0: the centroid of level-set triangle 500, inside the tet it was cut from
j = 500
point = band.V0[band.F0[j]].mean(axis=0)
vector = h[band.surface.face_tet[j]]
print("point", np.round(point, 4).tolist(), "vector", np.round(vector, 4).tolist())

comp = harmonic_completion(dcp, point[None], vector[None])
err = np.linalg.norm(comp.field - h) / np.linalg.norm(h)
print(f"coefficients in the harmonic basis: {np.round(comp.coefficients, 6).tolist()}")
print(f"misfit at the point {comp.residual:.1e}, condition number {comp.condition:.2f}")
print(f"completed field vs harmonic part, relative error on all {len(band.T)} tets: {err:.1e}")
assert comp.tets[0] == band.surface.face_tet[j]
assert comp.residual < 1e-10 and err < 1e-10

# a different arrow at the same point gives a different harmonic field: rotate it by 90 degrees
n = dcp.normals[comp.tets[0]]
other = harmonic_completion(dcp, point[None], np.cross(n, vector)[None])
cos = float(np.dot(other.coefficients, comp.coefficients)
            / (np.linalg.norm(other.coefficients) * np.linalg.norm(comp.coefficients)))
print(f"rotated arrow: coefficients {np.round(other.coefficients, 6).tolist()}, "
      f"cosine to the first {cos:.2f}")
assert other.residual < 1e-10 and abs(cos) < 0.99

# more vectors than needed: a least-squares fit, still exact for a harmonic field
idx = [500, 3000, 7000]
pts = np.array([band.V0[band.F0[i]].mean(axis=0) for i in idx])
vecs = h[band.surface.face_tet[idx]]
fit = harmonic_completion(dcp, pts, vecs)
print(f"3 vectors: misfit {fit.residual:.1e}, same coefficients: "
      f"{np.allclose(fit.coefficients, comp.coefficients)}")
assert fit.residual < 1e-10 and np.allclose(fit.coefficients, comp.coefficients)
print("RESULT t06: one vector determines the harmonic field, error", f"{err:.1e}")
