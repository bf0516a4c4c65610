"""Which bands the implicit decomposition accepts, and how it behaves on hard ones (issue 11):
thick bands refused by an exact count of dim ker B_V, near-degenerate surface weights without
solver failure, the kernel remainder's placement, and the harmonic agreement's FAIL path."""

from __future__ import annotations

import json

import numpy as np
import pytest

import meshing
from dec import primitives as P
from dec.geometry import triangle_areas
from hodge.implicit import SURFACE_FLOOR, ImplicitDecomposer, ker_B_V_dim


def _random(band, seed=0):
    return np.random.default_rng(seed).standard_normal((len(band.T), 3))


def _torus_phi(R=1.0, r=0.4):
    def phi(p):
        return np.hypot(np.hypot(p[:, 0], p[:, 1]) - R, p[:, 2]) - r
    return phi


def _area_ratio(band) -> float:
    s = band.surface
    a = np.bincount(s.face_tet, weights=triangle_areas(s.V0, s.F0), minlength=len(band.T))
    return float(a.min() / a.max())


# ------------------------------------------------------------------ dim ker B_V, exactly
@pytest.mark.parametrize("rings", [0, 1])
def test_ker_B_V_count_matches_a_dense_rank(rings):
    band = meshing.tet_band(meshing.shapes.sphere(), resolution=6, rings=rings, check=False)
    BV = band.surface.B_V.toarray()
    nullity = BV.shape[1] - np.linalg.matrix_rank(BV)
    assert ker_B_V_dim(band) == nullity
    assert (nullity == 1) == (rings == 0)        # crossing tets only: span(phi)


def test_crossing_bands_pass_the_check():
    for shape in ("sphere", "torus", "genus2"):
        band = meshing.tet_band(getattr(meshing.shapes, shape)())
        assert ImplicitDecomposer(band).ker_B_V_dim == 1


def test_two_component_level_set_has_one_kernel_vector_per_component():
    two = meshing.shapes.smooth_union(meshing.shapes.sphere(0.5, (-0.8, 0, 0)),
                                      meshing.shapes.sphere(0.5, (0.8, 0, 0)), 1e-6)
    band = meshing.tet_band(two, resolution=24, bounds=[[-1.6, -0.8, -0.8], [1.6, 0.8, 0.8]],
                            genus=0, check=False)
    assert band.topology["surface_betti"][0] == 2
    assert ker_B_V_dim(band) == 2
    res = ImplicitDecomposer(band).decompose(_random(band))
    assert res.report["status"] == "PASS"


@pytest.mark.parametrize("kind", ["rings", "width", "shell", "whole_grid"])
def test_thick_bands_are_refused_naming_the_cause_and_the_fix(kind):
    if kind == "rings":
        band = meshing.tet_band(meshing.shapes.torus(), rings=1)
    elif kind == "width":
        band = meshing.tet_band(meshing.shapes.torus(), width=0.15)
    elif kind == "shell":                     # a 3-layer torus shell, the level set inside
        V, T = P.thick_torus(thickness=0.3, n_major=16, n_minor=8, n_layers=3)
        band = meshing.band_from_arrays(V, T, _torus_phi()(V), genus=1)
    else:                                     # a user's tet mesh: grid cubes near the torus
        n, lo, hi = np.array([32, 32, 12]), np.array([-1.6, -1.6, -0.6]), np.array([1.6, 1.6, 0.6])
        centres = lo + (np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"),
                                 axis=-1) + 0.5) * (hi - lo) / n
        phi = _torus_phi(r=0.4123)             # no grid vertex exactly on the level set
        keep = np.abs(phi(centres.reshape(-1, 3))).reshape(tuple(n)) < 0.2
        V, T = P.kuhn_grid(tuple(n), lower=lo, upper=hi, keep=keep)
        band = meshing.band_from_arrays(V, T, phi(V), genus=1)
    assert band.topology["passed"]            # the topology check alone does not catch it
    assert ker_B_V_dim(band) > 1
    with pytest.raises(ValueError, match=r"dim ker B_V = \d+.*rings=0"):
        ImplicitDecomposer(band)


def test_level_set_through_band_vertices_is_refused_naming_snapping():
    """phi exactly at the level on a band vertex (an unsnapped user band): that vertex's row
    of B_V pins f instead of tying its edge, so the component count would not be dim ker
    B_V; refused, naming the fix. Snapped, the same band is accepted."""
    V, T = P.kuhn_grid((32, 32, 12), lower=(-1.6, -1.6, -0.6), upper=(1.6, 1.6, 0.6))
    phi = _torus_phi()(V)                  # (1.4, 0, 0) is a grid vertex with phi = 0
    assert np.any(phi == 0)
    band = meshing.band_from_arrays(V, T, phi, rings=0, genus=1)
    with pytest.raises(ValueError, match=r"exactly on band vertices.*snap"):
        ImplicitDecomposer(band)
    snapped = meshing.band_from_arrays(V, T, phi, rings=0, genus=1, snap=True)
    assert ImplicitDecomposer(snapped).ker_B_V_dim == 1


def test_the_crossing_part_of_a_thick_user_mesh_is_accepted():
    V, T = P.kuhn_grid((20, 20, 8), lower=(-1.6, -1.6, -0.6), upper=(1.6, 1.6, 0.6))
    band = meshing.band_from_arrays(V, T, _torus_phi()(V), rings=0, genus=1)
    res = ImplicitDecomposer(band).decompose(_random(band))
    assert res.report["status"] == "PASS"


# ------------------------------------------------------------------ near-degenerate weights
def _grazing_band(eps):
    """Torus band without snapping, the level moved so that a grid vertex sits eps * h from
    it: the level set grazes the tets around that vertex."""
    shp = meshing.shapes.torus()
    b0 = meshing.tet_band(shp, resolution=24, snap=False)
    vals = shp(b0.V)
    i = int(np.argmin(np.abs(vals)))
    return meshing.tet_band(shp, resolution=24, snap=False, level=vals[i] + eps * b0.spacing)


def test_level_set_within_1e_3_h_of_a_grid_vertex():
    """Before the weight floor this band stopped with SolverError (refinement stalled at
    1.44e-12 > 1e-12): level-set areas per tet span 4.7e-7. Now PASS with agreement 0.999."""
    band = _grazing_band(1e-3)
    assert _area_ratio(band) < 1e-6
    res = ImplicitDecomposer(band).decompose(_random(band))
    rep = res.report
    assert rep["status"] == "PASS"
    assert rep["orthogonality_residual"] < 1e-12 and rep["reconstruction_residual"] < 1e-10
    assert rep["harmonic_agreement"] > 0.99


def test_level_set_within_1e_6_h_solves_and_says_why_it_cannot_cross_check():
    """Areas spanning 1e-13: the decomposition is exact and orthogonal; the cross-check needs
    the explicit decomposition of M0, whose slivers (area 6e-15) it refuses, so the
    certificate FAILs and names that reason instead of passing unchecked."""
    band = _grazing_band(1e-6)
    assert _area_ratio(band) < 1e-12
    res = ImplicitDecomposer(band).decompose(_random(band))
    rep = res.report
    assert rep["orthogonality_residual"] < 1e-12 and rep["reconstruction_residual"] < 1e-10
    cross = next(c for c in rep.certificate.checks if c.name.startswith("principal cosines"))
    assert not cross.passed and "degenerate" in cross.detail and rep["status"] == "FAIL"


def test_jittered_unstructured_band():
    V, T = P.kuhn_grid((24, 24, 12), lower=(-1.5, -1.5, -0.6), upper=(1.5, 1.5, 0.6))
    h = 3.0 / 24
    Vj = V + np.random.default_rng(1).uniform(-0.15 * h, 0.15 * h, V.shape)
    band = meshing.band_from_arrays(Vj, T, _torus_phi()(Vj), rings=0, genus=1)
    res = ImplicitDecomposer(band).decompose(_random(band))
    rep = res.report
    assert rep["status"] == "PASS" and rep["harmonic_agreement"] > 0.99
    assert rep["orthogonality_residual"] < 1e-12 and rep["reconstruction_residual"] < 1e-10


def test_surface_weights_have_a_floor():
    band = _grazing_band(1e-6)
    dcp = ImplicitDecomposer(band)
    w = dcp.M[::3]
    assert w.min() >= SURFACE_FLOOR * (w.mean() - SURFACE_FLOOR * w.mean()) * (1 - 1e-12)
    assert w.min() / w.max() > SURFACE_FLOOR / 100


# ------------------------------------------------------------------ the kernel remainder
@pytest.fixture(scope="module")
def torus_pair():
    band = meshing.tet_band(meshing.shapes.torus())
    v = _random(band, 3)
    return band, v, ImplicitDecomposer(band).decompose(v), \
        ImplicitDecomposer(band, remainder="separate").decompose(v)


def test_default_parts_sum_to_v_and_the_remainder_is_reported(torus_pair):
    band, v, default, sep = torus_pair
    parts = ("normal", "curl_free", "div_free", "harmonic")
    total = sum(getattr(default, p) for p in parts)
    assert np.abs(total - v).max() < 1e-10 * np.abs(v).max()
    assert np.all(default.remainder == 0)
    assert default.report["reconstruction_residual"] < 1e-10
    # the separate variant's parts plus its remainder, and the same size reported
    assert np.abs(sum(getattr(sep, p) for p in parts) + sep.remainder - v).max() \
        < 1e-10 * np.abs(v).max()
    np.testing.assert_allclose(default.curl_free, sep.curl_free + sep.remainder,
                               atol=1e-12 * np.abs(v).max(), rtol=0)
    w = ImplicitDecomposer(band, remainder="separate").M
    x = v.reshape(-1)
    r = sep.remainder.reshape(-1)
    assert sep.report["kernel_remainder"] == pytest.approx(
        np.sqrt(r @ (w * r) / (x @ (w * x))), rel=1e-9)
    assert default.report["kernel_remainder"] == pytest.approx(
        sep.report["kernel_remainder"], rel=1e-9)
    assert 1e-4 < default.report["kernel_remainder"] < 0.05     # measured 0.009
    for p in parts:                                              # the other parts agree
        if p != "curl_free":
            np.testing.assert_allclose(getattr(default, p), getattr(sep, p), rtol=0,
                                       atol=1e-12 * np.abs(v).max())


def test_the_separate_remainder_is_not_harmonic(torus_pair):
    """The remainder lies in ker H2 but outside the certified space: M-orthogonal to the
    harmonic basis and with Rayleigh quotient lambda h^2 far above the harmonic ones."""
    band, v, _, sep = torus_pair
    dcp = ImplicitDecomposer(band, remainder="separate")
    H = dcp.harmonic_basis().reshape(2, -1)
    r = sep.remainder.reshape(-1)
    M = dcp.M
    assert np.abs(H @ (M * r)).max() < 1e-10 * np.sqrt(r @ (M * r))
    rho = (r @ (dcp.L_H @ r)) / (r @ (dcp.mass["M_T"] * r)) * band.spacing ** 2
    assert rho > 6.0                              # harmonic modes measured <= 3.0


def test_unknown_remainder_option_refused():
    with pytest.raises(ValueError, match="remainder must be"):
        ImplicitDecomposer(meshing.tet_band(meshing.shapes.torus()), remainder="harmonic")


# ------------------------------------------------------------------ harmonic agreement
def test_harmonic_agreement_can_fail():
    """The report's column selection of 2g directions of ker H2 is basis-dependent and far
    from the smooth harmonic fields: agreement 0.5-0.7, below 0.99, so the certificate
    FAILs (and the report says why)."""
    band = meshing.tet_band(meshing.shapes.torus())
    rep = ImplicitDecomposer(band, harmonic="report").decompose(_random(band)).report
    assert rep["harmonic_agreement"] < 0.99
    assert rep["status"] == "FAIL"
    good = ImplicitDecomposer(band).decompose(_random(band)).report
    assert good["harmonic_agreement"] > 0.99 and good["status"] == "PASS"


def test_sphere_report_is_strict_json():
    band = meshing.tet_band(meshing.shapes.sphere())
    rep = ImplicitDecomposer(band).decompose(_random(band)).report.to_dict()

    def refuse(token):
        raise ValueError(token)

    back = json.loads(json.dumps(rep, allow_nan=False), parse_constant=refuse)
    assert back["spectral_gap"] is None           # infinite for genus 0: null in JSON
    assert back["harmonic_agreement"] == 1.0      # genus 0: nothing to disagree on
