"""Harmonic completion (report 2.5) on implicit tori and the genus-2 shape."""

import numpy as np
import pytest

import meshing
from hodge.completion import harmonic_completion, locate_tets
from hodge.implicit import ImplicitDecomposer


@pytest.fixture(scope="module")
def torus():
    return ImplicitDecomposer(meshing.tet_band(meshing.shapes.torus()))


def surface_points(dcp, idx):
    b = dcp.band
    F = b.F0[idx]
    return b.V0[F].mean(axis=1), b.surface.face_tet[idx]


def test_one_vector_determines_the_torus_field(torus):
    H = torus.harmonic_basis()
    c_true = np.array([0.8, -1.7])
    h = np.tensordot(c_true, H, axes=1)
    pts, tets = surface_points(torus, np.array([123]))
    t = locate_tets(torus.V, torus.T, pts)
    # the centroid of a level-set face lies in the tet that face was cut from
    assert t[0] == tets[0]
    comp = harmonic_completion(torus, pts, h[t])
    np.testing.assert_allclose(comp.coefficients, c_true, rtol=1e-10)
    assert np.abs(comp.field - h).max() < 1e-10 * np.abs(h).max()
    assert comp.residual < 1e-12


def test_least_squares_reconstruction_from_many_vectors(torus):
    rng = np.random.default_rng(0)
    idx = rng.choice(len(torus.band.F0), 20, replace=False)
    pts, _ = surface_points(torus, idx)
    t = locate_tets(torus.V, torus.T, pts)
    # (a) a field of the harmonic space, sampled at 20 points: recovered exactly
    H = torus.harmonic_basis()
    h = np.tensordot([0.3, 1.1], H, axes=1)
    comp = harmonic_completion(torus, pts, h[t])
    assert comp.residual < 1e-12 and np.abs(comp.field - h).max() < 1e-10 * np.abs(h).max()
    # (b) the smooth harmonic field e_phi / rho: the least-squares fit leaves the band's
    # discretisation misfit (measured 0.048 with the default surface weights; 0.23 with the
    # report's volume weights, whose harmonic space is ~28% off the smooth field:
    # docs/implicit.md); the completed field points along e_phi / rho
    rho2 = pts[:, 0] ** 2 + pts[:, 1] ** 2
    u = np.stack([-pts[:, 1] / rho2, pts[:, 0] / rho2, np.zeros(len(pts))], axis=1)
    comp = harmonic_completion(torus, pts, u)
    assert 0.01 < comp.residual < 0.08
    c = torus.V[torus.T].mean(axis=1)
    r2 = c[:, 0] ** 2 + c[:, 1] ** 2
    ref = np.stack([-c[:, 1] / r2, c[:, 0] / r2, np.zeros(len(c))], axis=1)
    M = torus.mass["M_T"][::3]
    cos = (np.einsum("ij,ij->i", comp.field, ref) @ M) / np.sqrt(
        (np.einsum("ij,ij->i", comp.field, comp.field) @ M) * (np.einsum("ij,ij->i", ref, ref) @ M))
    assert cos > 0.99, cos                   # measured 0.998 (0.96 with volume weights)


def test_bad_input(torus):
    pts, _ = surface_points(torus, np.array([0, 1]))
    with pytest.raises(ValueError, match=r"\(p, 3\)"):
        harmonic_completion(torus, pts, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="finite"):
        harmonic_completion(torus, pts, np.full((2, 3), np.nan))
    with pytest.raises(ValueError, match="not inside the band"):
        harmonic_completion(torus, np.array([[10.0, 0, 0]]), np.ones((1, 3)))
    with pytest.raises(ValueError, match="at least g"):
        harmonic_completion(torus, pts[:0], np.zeros((0, 3)))
    sphere = ImplicitDecomposer(meshing.tet_band(meshing.shapes.sphere()))
    with pytest.raises(ValueError, match="genus 0"):
        harmonic_completion(sphere, pts, np.ones((2, 3)))
