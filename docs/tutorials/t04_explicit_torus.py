r"""Tutorial 4: the explicit Helmholtz-Hodge decomposition on a torus.

A tangent vector field ``v`` on a closed surface splits, uniquely and orthogonally, into

    v = grad f  +  J grad g  +  h        (curl-free + divergence-free + harmonic)

where ``J`` rotates by 90 degrees in the tangent plane and ``h`` is both curl- and
divergence-free. The harmonic fields form a space of dimension ``b_1 = 2g``: on the torus
(g = 1) there are two, circulating around the two kinds of loop the torus has.

Discretely (report Section 1, :mod:`hodge.explicit`), ``v`` is one vector per triangle, ``G_V``
the gradient of piecewise-linear vertex functions, ``JG_E = M_X^{-1} C^T`` the rotated
gradient of edge-midpoint functions; ``C G_V = 0`` and ``D JG_E = 0`` make the three parts
exactly ``M_X``-orthogonal (``M_X`` = triangle areas), and two sparse Poisson solves give
``f`` and ``g``. The harmonic basis comes from cohomology generators, and its dimension is
checked against gudhi's Betti numbers.

We build ``v`` from known parts, decompose it and get each part back to round-off. A picture of
the parts is written to ``$HODGE_TUTORIAL_OUT`` (default: a new temporary directory).

Run: ``python docs/tutorials/t04_explicit_torus.py``
"""

import os
import tempfile
from pathlib import Path

import numpy as np

from dec import primitives as P
from hodge import Decomposer
from hodge import operators as ops
from hodge.pictures import plot_parts

V, F = P.torus(R=1.0, r=0.4, n_major=48, n_minor=24)
dcp = Decomposer(V, F)
top = dcp.topology
print(f"torus: {len(V)} vertices, {len(F)} triangles, Betti {top['betti']}, genus {top['genus']}")

H = dcp.harmonic_basis()                         # (2g, m, 3), M_X-orthonormal
print(f"harmonic basis: {H.shape[0]} fields (expected 2g = {top['expected_harmonic_dim']})")
assert H.shape[0] == 2 == top["expected_harmonic_dim"]

# known parts: gradient of f, rotated gradient of g (vertex functions), and 0.7 h1 - 1.3 h2
x, y, z = V.T
f = x * y + z
g = np.sin(2 * np.arctan2(y, x)) * z
n = ops.face_normals(V, F)
grad_f = (dcp.G_V @ f).reshape(-1, 3)
rot_g = np.cross(n, (dcp.G_V @ g).reshape(-1, 3))          # J grad g
c = np.array([0.7, -1.3])
harm = np.tensordot(c, H, axes=1)
v = grad_f + rot_g + harm

res = dcp.decompose(v)
rep = res.report


def rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


errors = {"curl-free": rel(res.curl_free, grad_f), "divergence-free": rel(res.div_free, rot_g),
          "harmonic": rel(res.harmonic, harm)}
print("harmonic dim: expected", rep["expected_harmonic_dim"], "found", rep["harmonic_dim"])
print(f"orthogonality residual {rep['orthogonality_residual']:.1e}, "
      f"reconstruction residual {rep['reconstruction_residual']:.1e}")
for name, e in errors.items():
    print(f"  {name:16} part recovered to {e:.1e} (relative)")
coeffs = np.array(rep["harmonic_coefficients"])
print(f"harmonic coefficients: {np.round(coeffs, 12).tolist()} (put in: {c.tolist()})")
assert rep["harmonic_dim"] == rep["expected_harmonic_dim"] == 2
assert rep["orthogonality_residual"] < 1e-12 and rep["reconstruction_residual"] < 1e-12
assert max(errors.values()) < 1e-9
assert np.allclose(coeffs, c, atol=1e-9)

# the potentials are defined up to a constant: both come back with zero mean
df = f - f.mean()
print(f"potential f recovered to {rel(res.f - res.f.mean(), df):.1e}")
assert rel(res.f - res.f.mean(), df) < 1e-8

out = Path(os.environ.get("HODGE_TUTORIAL_OUT") or tempfile.mkdtemp(prefix="hodge-t04-"))
out.mkdir(parents=True, exist_ok=True)
png = plot_parts(V, F, {"input v": v, "curl-free G_V f": res.curl_free,
                        "divergence-free JG_E g": res.div_free, "harmonic h": res.harmonic},
                 out / "t04_explicit_torus.png", title="explicit HHD on a torus")
assert Path(png).stat().st_size > 10_000
print("wrote", png)
print("RESULT t04: harmonic dim 2 = 2g, parts recovered")
