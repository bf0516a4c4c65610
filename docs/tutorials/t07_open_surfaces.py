r"""Tutorial 7: surfaces with boundary, and the two boundary conditions.

On a surface with boundary the Helmholtz-Hodge decomposition ``v = grad f + J grad g + h``
is unique only once a boundary condition is chosen (Poelke & Polthier 2016, for the
piecewise-constant face fields used here):

* **tangential** (``boundary="tangential"``, the default): ``f`` free, ``g = 0`` on the
  boundary edges; the harmonic fields are tangent to the boundary;
* **normal** (``boundary="normal"``): ``f = 0`` on the boundary vertices, ``g`` free; the
  harmonic fields are normal to the boundary.

Both harmonic spaces have dimension ``b1 = 2g + b - 1`` (``g`` the genus, ``b`` the number of
boundary loops): ``b1(M)`` for the tangential one, ``b1(M, dM)`` for the normal one (equal by
Lefschetz duality; the library computes the second one independently with gudhi, on the
surface with a cone over its boundary).

The planar annulus ``1 <= r <= 2`` has ``b1 = 1``: its tangential harmonic field is
``e_theta / r`` (it circulates around the hole) and its normal one ``e_r / r`` (it flows from
one boundary circle to the other). We check both, and that the error falls like ``h`` under
refinement. Then a torus with two holes: ``b1 = 2 + 2 - 1 = 3`` for both conditions.

Run: ``python docs/tutorials/t07_open_surfaces.py`` (a picture goes to
``$HODGE_TUTORIAL_OUT``, default a new temporary directory).
"""

import os
import tempfile
from pathlib import Path

import numpy as np

from dec import primitives as P
from hodge import Decomposer
from hodge.pictures import plot_parts


def annulus_fields(n_radial):
    V, F = P.annulus(r_in=1.0, r_out=2.0, n_radial=n_radial)
    c = V[F].mean(axis=1)                                  # face centroids
    r2 = c[:, 0] ** 2 + c[:, 1] ** 2
    e_theta = np.column_stack([-c[:, 1], c[:, 0], 0 * r2]) / r2[:, None]    # e_theta / r
    e_r = np.column_stack([c[:, 0], c[:, 1], 0 * r2]) / r2[:, None]         # e_r / r
    return V, F, e_theta, e_r


def rel_error(dcp, a, b):
    w = dcp.weights                                        # face areas
    return float(np.sqrt((w * ((a - b) ** 2).sum(1)).sum() / (w * (b ** 2).sum(1)).sum()))


errors = {"tangential": [], "normal": []}
hs = []
for n in (4, 8, 16):
    V, F, e_theta, e_r = annulus_fields(n)
    hs.append(float(np.linalg.norm(V[F[:, 1]] - V[F[:, 0]], axis=1).max()))
    for bc, field in (("tangential", e_theta), ("normal", e_r)):
        dcp = Decomposer(V, F, boundary=bc)
        res = dcp.decompose(field)
        rep = res.report
        assert rep.harmonic_dim == rep["b1"] == rep["relative_b1"] == 1 and rep.passed
        errors[bc].append(rel_error(dcp, res.harmonic, field))
for bc, e in errors.items():
    rate = np.polyfit(np.log(hs), np.log(e), 1)[0]
    print(f"annulus, {bc:10s}: harmonic part vs {'e_theta' if bc == 'tangential' else 'e_r'}/r"
          f" errors {', '.join(f'{x:.2e}' for x in e)}, rate {rate:.2f}")
    assert 0.9 < rate < 1.2

# the other field has no harmonic part: e_r / r = grad log r is curl-free with f free
# (tangential), e_theta / r = J grad log r is divergence-free with g free (normal)
V, F, e_theta, e_r = annulus_fields(8)
for bc, other in (("tangential", e_r), ("normal", e_theta)):
    dcp = Decomposer(V, F, boundary=bc)
    share = rel_error(dcp, dcp.decompose(other).harmonic + other, other)
    print(f"annulus, {bc:10s}: harmonic share of the other field {share:.1e}")
    assert share < 1e-10

# a torus with two holes: b1 = 2g + b - 1 = 3 for both conditions
V, F = P.holed_torus(2)
rng = np.random.default_rng(0)
v = rng.standard_normal((len(F), 3))
n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
n /= np.linalg.norm(n, axis=1, keepdims=True)
v -= np.einsum("ij,ij->i", v, n)[:, None] * n              # tangent
pictures = {}
for bc in ("tangential", "normal"):
    dcp = Decomposer(V, F, boundary=bc)
    res = dcp.decompose(v)
    rep = res.report
    print(f"holed torus, {bc:10s}: g = {rep['genus']}, b = {rep['boundary_loops']}, "
          f"b1 = {rep['b1']}, relative b1 = {rep['relative_b1']}, harmonic dim "
          f"{rep.harmonic_dim} {rep.certificate.status}, orthogonality "
          f"{rep.orthogonality_residual:.1e}, boundary residual {rep['boundary_residual']:.1e}")
    assert rep.harmonic_dim == 3 and rep.passed and rep.orthogonality_residual < 1e-10
    pictures[f"harmonic part ({bc})"] = res.harmonic
    edges = dcp.complex.simplices(1)[dcp.surface_boundary.edge_mask]

out = Path(os.environ.get("HODGE_TUTORIAL_OUT") or tempfile.mkdtemp())
out.mkdir(parents=True, exist_ok=True)
png = plot_parts(V, F, pictures, out / "t07_open_surfaces.png", boundary_edges=edges,
                 title="torus with two holes: the two harmonic parts of one field")
print(f"wrote {png}")
print("RESULT t07: annulus e_theta/r and e_r/r at rate 1, holed torus b1 = 3 both ways")
