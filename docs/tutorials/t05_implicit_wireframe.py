r"""Tutorial 5: the implicit decomposition on a genus-3 level set, and its spectral gap.

When the surface is only given implicitly, as the zero set ``S0 = {phi = 0}`` of a function, we
need no surface mesh to decompose a field: the implicit method (report Section 2,
:mod:`hodge.implicit`) works on a thin band of tetrahedra around ``S0`` and splits a tet field

    v = normal + curl-free + divergence-free + harmonic (+ remainder)

with tangential operators (the gradient projected onto the level sets, ``G_phi``, and a
tangential curl ``C_phi``). The band must have the topology of ``S0`` -- it is checked with
gudhi when it is built -- so that its harmonic space has dimension ``2g``.

The discrete kernel ``ker H2`` is usually *larger* than ``2g``: it also holds a few spurious,
"nearly harmonic" fields of the jagged band. The harmonic fields are the ``2g`` with the lowest
Rayleigh quotients of ``L_H``; the *spectral gap* ``lambda_{2g+1} / lambda_{2g}`` says how
clearly they stand apart from the rest (well above 1 means the choice is unambiguous).

The wireframe (a thickened tetrahedron graph, ``K4``) has genus ``E - V + 1 = 6 - 4 + 1 = 3``:
6 harmonic fields. We use a coarser grid than the default (24 cubes per side instead of 40) so
that the script runs in a few seconds; docs/implicit.md gives the default band's numbers.

Run: ``python docs/tutorials/t05_implicit_wireframe.py``
"""

import time

import numpy as np

import meshing
from hodge import ImplicitDecomposer
from meshing import shapes

t0 = time.perf_counter()
phi = shapes.wireframe()
band = meshing.tet_band(phi, resolution=24)        # topology checked (raises if wrong)
top = band.topology
print(band)
print(f"band Betti {top['band_betti']}, level set Betti {top['surface_betti']}, "
      f"genus {top['genus']} (expected {phi.genus}), check passed: {top['passed']}")
assert top["passed"] and top["band_betti"] == [1, 6, 1, 0] and top["genus"] == 3

dcp = ImplicitDecomposer(band)
v = np.random.default_rng(0).standard_normal((len(band.T), 3))    # a random tet field
res = dcp.decompose(v)
rep = res.report
q = np.array(rep["rayleigh_quotients"])
print(f"dim ker H2 = {rep['ker_H2_dim']}, harmonic dim: expected 2g = "
      f"{rep['expected_harmonic_dim']}, found {rep['harmonic_dim']}")
print("lowest Rayleigh quotients of L_H:", np.round(q, 1).tolist())
print(f"spectral gap lambda_7 / lambda_6 = {rep['spectral_gap']:.2f}")
print(f"orthogonality residual {rep['orthogonality_residual']:.1e}, "
      f"tangential residual {rep['tangential_residual']:.1e}, "
      f"remainder (ker H2 beyond 2g) {rep['kernel_remainder']:.1e}")
assert rep["harmonic_dim"] == rep["expected_harmonic_dim"] == 6
assert rep["ker_H2_dim"] >= 6
assert rep["spectral_gap"] > 3
assert np.isclose(rep["spectral_gap"], q[6] / q[5])
assert rep["orthogonality_residual"] < 1e-10 and rep["tangential_residual"] < 1e-10

# the parts, restricted to the marching-tets mesh M0, are tangent to it
n0 = np.cross(*(band.V0[band.F0[:, i]] - band.V0[band.F0[:, 0]] for i in (1, 2)))
n0 /= np.linalg.norm(n0, axis=1, keepdims=True)
h0 = res.surface["harmonic"]
normal_part = np.abs(np.einsum("ij,ij->i", h0, n0)).max() / np.abs(h0).max()
print(f"harmonic part on M0 ({len(band.F0)} triangles): normal component {normal_part:.1e}")
assert normal_part < 1e-10
print(f"total time {time.perf_counter() - t0:.1f} s")
print("RESULT t05: harmonic dim 6 = 2g, spectral gap", f"{rep['spectral_gap']:.2f}")
