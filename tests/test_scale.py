"""Scale invariance (issue 12): the explicit decomposition is equivariant under scaling the
coordinates, the weights and the field by any factor up to 1e+-150 (normalised internally by
powers of two), and rows of V that no face uses are dropped instead of refused."""

from __future__ import annotations

import numpy as np
import pytest

from dec import primitives as P
from hodge import Decomposer
from hodge import operators as ops


def _field(V, F, seed=0):
    n = ops.face_normals(V, F)
    v = np.random.default_rng(seed).standard_normal((len(F), 3))
    return v - np.einsum("ij,ij->i", v, n)[:, None] * n


@pytest.fixture(scope="module")
def reference():
    V, F = P.holed_torus(2, hole_radius=0.25, n_major=24, n_minor=12)
    v = _field(V, F)
    return V, F, v, Decomposer(V, F).decompose(v)


@pytest.mark.parametrize("s", [1e-150, 1e-100, 1e-70, 1e70, 1e100, 1e150, 2.0 ** 40])
def test_coordinates_scaled_by_any_factor(reference, s):
    """Parts unchanged, potentials scaled by s, loop lengths by s, areas by s^2. Before the
    normalisation, 1e+-100 failed (areas overflowed or vanished: 'degenerate triangles',
    'weights have NaN or inf')."""
    V, F, v, ref = reference
    res = Decomposer(V * s, F).decompose(v)
    assert res.report["status"] == "PASS"
    for name in ("curl_free", "div_free", "harmonic"):
        np.testing.assert_allclose(getattr(res, name), getattr(ref, name), rtol=0,
                                   atol=1e-10 * np.abs(v).max())
    for key in ("f", "g"):
        p, q = getattr(res, key) / s, getattr(ref, key)
        np.testing.assert_allclose(p - p.mean(), q - q.mean(), rtol=0,
                                   atol=1e-10 * np.abs(q).max())
    lengths = [lp["length"] for lp in res.report["loops"]]
    want = [lp["length"] * s for lp in ref.report["loops"]]
    np.testing.assert_allclose(lengths, want, rtol=1e-12)
    assert res.report["orthogonality_residual"] < 1e-12


def test_powers_of_two_scale_exactly(reference):
    V, F, v, ref = reference
    res = Decomposer(V * 2.0 ** 60, F).decompose(v)
    for name in ("curl_free", "div_free", "harmonic"):
        assert np.array_equal(getattr(res, name), getattr(ref, name)), name


def test_operators_are_in_the_input_units(reference):
    """The public operators describe the user's mesh, whatever the internal units."""
    V, F, _, _ = reference
    s = 1e100
    a, b = Decomposer(V, F), Decomposer(V * s, F)
    assert b.length_scale != 1.0 and a.length_scale == 1.0
    for name, power in (("G_V", -1), ("C", 1), ("D", 1), ("JG_E", -1), ("L_V", 0),
                        ("L_E", 0), ("M_X", 2)):
        A, B = getattr(a, name), getattr(b, name)
        assert abs(A * s ** power - B).max() <= 1e-12 * abs(A * s ** power).max(), name
    np.testing.assert_allclose(b.areas, a.areas * s ** 2, rtol=1e-12)
    np.testing.assert_array_equal(b.V, V * s)                    # the input, unchanged


@pytest.mark.parametrize("c", [1e-300, 1e300])
def test_user_weights_of_any_size(reference, c):
    V, F, v, _ = reference
    w = np.random.default_rng(1).uniform(0.5, 2.0, len(F))
    a = Decomposer(V, F, inner_product=w).decompose(v)
    b = Decomposer(V, F, inner_product=w * c).decompose(v)
    assert b.report["status"] == "PASS"
    for name in ("curl_free", "div_free", "harmonic"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0,
                                   atol=1e-10 * np.abs(v).max())
    ga, gb = a.g - a.g.mean(), (b.g - b.g.mean()) / c          # g scales with the weights
    np.testing.assert_allclose(gb, ga, rtol=0, atol=1e-10 * np.abs(ga).max())


def test_unreferenced_vertices_are_dropped(reference):
    """read_mesh keeps vertices that no face uses; the decomposition drops them (it used to
    fail with 'matmul: dimension mismatch'), says how many, and maps its vertices back."""
    V, F, v, ref = reference
    extra = np.array([[9.0, 9.0, 9.0], [8.0, 8.0, 8.0]])
    V2 = np.vstack([extra[:1], V, extra[1:]])
    dcp = Decomposer(V2, F + 1)
    res = dcp.decompose(v)
    assert dcp.unreferenced_vertices == 2
    np.testing.assert_array_equal(dcp.vertex_rows, np.arange(1, len(V) + 1))
    np.testing.assert_array_equal(dcp.V, V)
    np.testing.assert_array_equal(dcp.F, Decomposer(V, F).F)
    for name in ("curl_free", "div_free", "harmonic"):
        np.testing.assert_allclose(getattr(res, name), getattr(ref, name), rtol=0,
                                   atol=1e-12 * np.abs(v).max())
    assert len(res.f) == len(V)
    assert res.report["unreferenced_vertices"] == 2


@pytest.mark.parametrize("c", [1e-300, 1e-150, 1e150, 1e300])
def test_fields_of_any_magnitude(reference, c):
    """Parts and potentials scale with the field, and the residuals measure the same
    round-off as for a unit field (a field of 1e-300 used to report residuals of exactly 0,
    one of 1e160 NaN)."""
    V, F, v, ref = reference
    dcp = Decomposer(V, F)
    res = dcp.decompose(v * c)
    rep = res.report
    assert rep["status"] == "PASS"
    for name in ("curl_free", "div_free", "harmonic"):
        np.testing.assert_allclose(getattr(res, name) / c, getattr(ref, name), rtol=0,
                                   atol=1e-12 * np.abs(v).max())
    np.testing.assert_allclose(np.array(rep["harmonic_coefficients"]) / c,
                               ref.report["harmonic_coefficients"], rtol=1e-10)
    for key in ("reconstruction_residual", "orthogonality_residual"):
        assert 0 < rep[key] < 1e-12                    # measured, not vacuous
        assert rep[key] == pytest.approx(ref.report[key], rel=0.5, abs=1e-15)


def test_implicit_and_cochain_fields_of_any_magnitude():
    import meshing
    from dec import SimplicialComplex, hodge_decomposition
    from hodge import ImplicitDecomposer

    band = meshing.tet_band(meshing.shapes.torus(), resolution=20)
    dcp = ImplicitDecomposer(band)
    w = np.random.default_rng(2).standard_normal((len(band.T), 3))
    a, b = dcp.decompose(w), dcp.decompose(w * 1e-300)
    assert b.report["status"] == "PASS" and b.report["reconstruction_residual"] > 0
    np.testing.assert_allclose(b.curl_free / 1e-300, a.curl_free, rtol=0,
                               atol=1e-10 * np.abs(w).max())
    V, F = P.torus(n_major=12, n_minor=6)
    sc = SimplicialComplex(F, points=V)
    x = np.random.default_rng(3).standard_normal(sc.n_simplices(1))
    p, q = hodge_decomposition(sc, 1, x), hodge_decomposition(sc, 1, x * 1e250)
    assert q.report["status"] == "PASS"
    for name in p.parts:
        np.testing.assert_allclose(q.parts[name] / 1e250, p.parts[name], rtol=0,
                                   atol=1e-10 * np.abs(x).max())


def test_implicit_band_scaled_coordinates():
    """The implicit decomposition of a band scaled by 1e+-30 (coordinates and phi) has the
    same parts; beyond its float64 range (extent 1e40) it refuses with a clear error."""
    import meshing
    from hodge import ImplicitDecomposer

    band = meshing.tet_band(meshing.shapes.torus(), resolution=20)
    w = np.random.default_rng(4).standard_normal((len(band.T), 3))
    ref = ImplicitDecomposer(band).decompose(w)
    for s in (1e-30, 1e30):
        scaled = meshing.band_from_arrays(band.V * s, band.T, band.values * s, rings=0,
                                          genus=1)
        res = ImplicitDecomposer(scaled).decompose(w)
        assert res.report["status"] == "PASS"
        for name in ("normal", "curl_free", "div_free", "harmonic"):
            np.testing.assert_allclose(getattr(res, name), getattr(ref, name), rtol=0,
                                       atol=1e-8 * np.abs(w).max())
    huge = meshing.band_from_arrays(band.V * 1e45, band.T, band.values * 1e45, rings=0,
                                    genus=1)
    with pytest.raises(ValueError, match="extent"):
        ImplicitDecomposer(huge)


def test_field_near_the_float64_maximum(reference):
    """round(log2(1.5e308)) = 1024: the unit became inf and the parts NaN while the report
    looked clean; the unit is now 2^(e-1) <= the largest entry, always finite."""
    V, F, v, ref = reference
    c = 1.5e308 / np.abs(v).max()
    res = Decomposer(V, F).decompose(v * c)
    assert np.isfinite(res.curl_free).all() and res.report["status"] == "PASS"
    np.testing.assert_allclose(res.curl_free / c, ref.curl_free, rtol=0,
                               atol=1e-12 * np.abs(v).max())


def test_coordinates_beyond_the_range_are_refused(reference):
    V, F, _, _ = reference
    with pytest.raises(ValueError, match="rescale the mesh"):
        Decomposer(V * 1e300, F)
