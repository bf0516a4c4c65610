"""Second formulation: DEC Hodge decomposition of primal 1-cochains (d0, cotan star), checked
against the face-based explicit decomposition."""

import numpy as np
import pytest
from test_explicit import _torus_fields, random_tangent_field

from dec import primitives as P
from hodge import Decomposer
from hodge.primal import PrimalDecomposer, face_field_to_cochain


def _mnorm(dcp, w):
    x = w.reshape(-1)
    return float(np.sqrt(x @ (dcp.M_X @ x)))


@pytest.mark.parametrize("build, star", [
    (lambda: P.icosphere(3), "circumcentric"),
    (lambda: P.torus(n_major=32, n_minor=16, staggered=True), "circumcentric"),
    (lambda: P.genus_surface(2), "barycentric"),
    (lambda: P.genus_surface(3), "barycentric"),
])
def test_same_harmonic_dimension_and_dec_identities(build, star):
    V, F = build()
    dcp = Decomposer(V, F)
    pd = PrimalDecomposer(dcp, star=star)
    v = random_tangent_field(V, F, 7)
    res = dcp.decompose(v)
    out = pd.decompose(face_field_to_cochain(dcp, v))
    assert out["harmonic_dim"] == res.report["harmonic_dim"] == res.report["expected_harmonic_dim"]
    assert out["orthogonality_residual"] < 1e-10
    assert out["harmonic_residual"] < 1e-8
    gamma = out["harmonic"]
    scale = np.abs(gamma).max() + np.abs(out["exact"]).max()
    assert np.abs(pd.d1 @ gamma).max() < 1e-10 * scale                       # closed
    assert np.abs(pd.d0.T @ (pd.star1 * gamma)).max() < 1e-10 * scale * pd.star1.max()  # coclosed
    H = pd.harmonic_basis()
    np.testing.assert_allclose(pd.inner(H, H), np.eye(H.shape[1]), atol=1e-12)


def test_harmonic_parts_agree_and_converge_at_second_order():
    hs, diffs = [], []
    for n in (16, 32, 64):
        V, F = P.torus(n_major=2 * n, n_minor=n, staggered=True)
        grad_f, rot_g, h1, h2 = _torus_fields(V, F, 1.0, 0.4)
        dcp = Decomposer(V, F)
        pd = PrimalDecomposer(dcp, star="circumcentric")
        v = grad_f + rot_g + 0.7 * h1 - 1.3 * h2
        h_face = dcp.decompose(v).harmonic
        h_dec = pd.harmonic_face_field(pd.decompose(face_field_to_cochain(dcp, v))["harmonic"])
        hs.append(np.mean(np.linalg.norm(V[F[:, 1]] - V[F[:, 0]], axis=1)))
        diffs.append(_mnorm(dcp, h_dec - h_face) / _mnorm(dcp, h_face))
    rate = np.polyfit(np.log(hs), np.log(diffs), 1)[0]
    # measured: 3.9e-3, 9.8e-4, 2.5e-4 (slope 2.0): both discretise the same harmonic field
    assert diffs[-1] < 1e-3
    assert 1.7 < rate < 2.3, (rate, diffs)


def test_barycentric_star_is_inconsistent_for_harmonic_parts():
    # The diagonal barycentric star does not converge to the smooth metric on 1-forms: the two
    # formulations then disagree by ~15% at every resolution (measured 0.150, 0.152, 0.153).
    diffs = []
    for n in (16, 32):
        V, F = P.torus(n_major=2 * n, n_minor=n, staggered=True)
        grad_f, _rot_g, h1, h2 = _torus_fields(V, F, 1.0, 0.4)
        dcp = Decomposer(V, F)
        pd = PrimalDecomposer(dcp, star="barycentric")
        v = grad_f + 0.7 * h1 - 1.3 * h2
        h_face = dcp.decompose(v).harmonic
        h_dec = pd.harmonic_face_field(pd.decompose(face_field_to_cochain(dcp, v))["harmonic"])
        diffs.append(_mnorm(dcp, h_dec - h_face) / _mnorm(dcp, h_face))
    assert min(diffs) > 0.05 and diffs[1] > 0.9 * diffs[0]


def test_non_delaunay_mesh_refused_for_cotan_star():
    V, F = P.torus(n_major=32, n_minor=16)          # right-angled pairs: zero cotan weights
    with pytest.raises(ValueError, match="not Delaunay"):
        PrimalDecomposer((V, F), star="circumcentric")
    with pytest.raises(ValueError, match="even n_minor"):
        P.torus(n_minor=7, staggered=True)
