"""Implicit Helmholtz-Hodge decomposition on tetrahedral bands (report Section 2,
``hodge.implicit``): agreement with the dense oracle of the report's formulas on small bands,
the tilde identities of report 2.4, the report's harmonic selection against the Rayleigh one,
structure on the default bands, known answers, bad input (convergence on the level-set mesh M0
under grid refinement: tests/test_implicit_convergence.py).

Conventions of this file: fields on the band are flattened ``(3k,)`` (columns ``(3k, m)``);
``M`` is the diagonal tet mass ``M_T`` (tet volume on each component); "relative" errors are
M_T-norms divided by the M_T-norm of the field they are about, and operator residuals are
measured against the size of the terms that cancel (:func:`cancellation_residual`), so every
tolerance is scale-free.
"""

from types import SimpleNamespace

import numpy as np
import pytest
import scipy.sparse as sp
from oracle.implicit_reference import ReferenceImplicit

import meshing
from dec import SimplicialComplex, TopologyError
from dec import primitives as P
from hodge import implicit_operators as iop
from hodge import operators as ops
from hodge.implicit import ImplicitDecomposer, decompose_implicit


# ================================================================================ helpers
def m_orthonormal(B, MT):
    """An M-orthonormal basis (columns) of the span of the columns of ``B``."""
    w = np.sqrt(MT)
    Q, _ = np.linalg.qr(w[:, None] * B)
    return Q / w[:, None]


def cosines(A, B, MT):
    """Cosines of the principal angles between the spans of two M-orthonormal bases."""
    if A.shape[1] == 0 or B.shape[1] == 0:
        return np.ones(0)
    return np.linalg.svd(A.T @ (MT[:, None] * B), compute_uv=False)


def mnorm(x, MT):
    return float(np.sqrt(np.sum(MT[:, None] * x.reshape(len(MT), -1) ** 2)))


def cancellation_residual(A, X):
    """``max |A X| / max (|A| |X|)``: the residual relative to the terms that cancel in it
    (round-off gives ~1e-16 to 1e-13 here, whatever the mesh size and the scale)."""
    return float(np.abs(A @ X).max() / (abs(A) @ np.abs(X)).max())


def columns(basis):
    """``(d, k, 3)`` basis fields -> ``(3k, d)`` columns."""
    d, k, _ = basis.shape
    return basis.reshape(d, 3 * k).T


def sampled_kernel(dcp, n_samples, seed=0):
    r"""M-orthonormal basis of :math:`\ker H_2` from the public projector: the span of
    :math:`P_H` applied to random fields, its rank counted against the size of the samples
    (absolute, not against the largest singular value: a trivial kernel gives round-off)."""
    k = len(dcp.band.T)
    R = np.random.default_rng(seed).standard_normal((3 * k, n_samples))
    X = dcp.project_harmonic_space(R)
    w = np.sqrt(dcp.mass["M_T"])
    U, s, _ = np.linalg.svd(w[:, None] * X, full_matrices=False)
    d = int((s > 1e-8 * np.linalg.norm(w[:, None] * R, axis=0).max()).sum())
    assert d < n_samples, "not enough samples to span ker H2"
    return U[:, :d] / w[:, None]


def random_field(k, seed=0):
    return np.random.default_rng(seed).standard_normal((k, 3))


# ================================================================================ small bands
def sphere_band():
    """Crossing-tet band of the unit sphere SDF on a 6-cube grid: 516 tets."""
    return meshing.tet_band(meshing.shapes.sphere(), resolution=6)


def torus_shell_band(n_major=8, n_minor=4):
    """One-layer shell T^2 x [0, 1] of ``thick_torus`` (6 n_major n_minor tets, 192 by
    default) with values (distance to the tube's centre circle) - r: the level set is the mid
    torus of the shell."""
    R, r = 1.0, 0.4
    V, T = P.thick_torus(R=R, r=r, thickness=0.15, n_major=n_major, n_minor=n_minor,
                         n_layers=1)
    values = np.hypot(np.hypot(V[:, 0], V[:, 1]) - R, V[:, 2]) - r
    return meshing.band_from_arrays(V, T, values)


def genus2_prism_band(eps=0.1):
    """Prism shell around the voxel genus-2 surface ``genus_surface(2, 1, smooth=0)`` (48
    vertices, 100 triangles, so 300 tets): inner and outer copies offset by -/+ eps times the
    area-weighted vertex normals, values -1 inside and +1 outside (the level set is the
    surface itself). Each prism over a triangle with global indices a < b < c (upper copies
    a' = a + n, ...) is split into (a, b, c, c'), (a, b, b', c'), (a, a', b', c'): every quad
    side is cut along the diagonal from its smallest-index vertex, so two prisms sharing a side
    cut it the same way (conforming). band_from_arrays reorients the negative tets."""
    V, F = P.genus_surface(2, resolution=1, smooth=0)
    n = len(V)
    area_normals = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    vn = np.zeros_like(V)
    for i in range(3):
        np.add.at(vn, F[:, i], area_normals)
    vn /= np.linalg.norm(vn, axis=1)[:, None]
    W = np.vstack([V - eps * vn, V + eps * vn])
    a, b, c = np.sort(F, axis=1).T
    T = np.concatenate([np.stack([a, b, c, c + n], axis=1),
                        np.stack([a, b, b + n, c + n], axis=1),
                        np.stack([a, a + n, b + n, c + n], axis=1)])
    values = np.concatenate([-np.ones(n), np.ones(n)])
    return meshing.band_from_arrays(W, T, values)


SMALL_BANDS = {"sphere": (sphere_band, 0, 516), "torus": (torus_shell_band, 1, 192),
               "genus2": (genus2_prism_band, 2, 300)}


@pytest.mark.parametrize("name", sorted(SMALL_BANDS))
def test_small_bands_have_the_topology_of_their_level_set(name):
    build, genus, n_tets = SMALL_BANDS[name]
    band = build()
    top = band.topology
    assert top["passed"], top["problems"]
    assert top["genus"] == genus
    assert top["band_betti"] == [1, 2 * genus, 1, 0]
    assert len(band.T) == n_tets <= 700            # the dense oracle is O(k^3)


@pytest.fixture(scope="module", params=[pytest.param("sphere", marks=pytest.mark.slow),
                                        "torus", "genus2"])
def oracle(request):
    """The dense oracle and the sparse decomposer on one small band (built once)."""
    build, genus, _ = SMALL_BANDS[request.param]
    band = build()
    ref = ReferenceImplicit(band.V, band.T, band.values - band.level, band.surface)
    # the oracle transcribes the report: its volume weights, the remainder kept apart
    dcp = ImplicitDecomposer(band, weights="volume", remainder="separate")
    MT = dcp.mass["M_T"]
    return SimpleNamespace(name=request.param, band=band, ref=ref, dcp=dcp, genus=genus,
                           MT=MT, K_ref=m_orthonormal(ref.ker_H2, MT))


# ================================================================================ 1. oracle
def test_oracle_parts_match_sparse_parts(oracle):
    # measured (M_T-norm error / |v|): normal 0; curl-free 1.8e-15 (torus), 7.5e-16 (genus2),
    # 1.8e-15 (sphere); divergence-free 1.0e-14, 1.0e-14, 8.5e-13. One random field: the
    # parts are linear in v, and each dense least-squares fit costs seconds on the sphere.
    ref, dcp, MT = oracle.ref, oracle.dcp, oracle.MT
    assert ref.constraint_residual < 1e-9          # the oracle's A_F g = b_F (measured 2e-12)
    v = random_field(len(oracle.band.T), seed=1)
    x = v.reshape(-1)
    res = dcp.decompose(v)
    nv = mnorm(x, MT)
    for name, want in (("normal", ref.normal_part(x)), ("curl_free", ref.curl_free(x)),
                       ("div_free", ref.div_free(x))):
        got = getattr(res, name).reshape(-1)
        assert mnorm(got - want, MT) < 1e-8 * nv, (oracle.name, name)
        assert mnorm(want, MT) > 0.2 * nv           # each part is a sizeable share of v


def test_oracle_tilde_identities(oracle):
    r"""Report 2.4: :math:`\tilde C \tilde G = \widetilde{JG}^T M_T \tilde G = 0` and
    :math:`\tilde D \widetilde{JG} = \tilde G^T M_T \widetilde{JG} = 0` (measured 2.8e-16 to
    3.5e-16 of the cancelling terms on the three bands; C_phi G_phi 2.7e-16 to 6.8e-16)."""
    ref = oracle.ref
    C_t = ref.JGt.T @ ref.MT
    D_t = ref.Gt.T @ ref.MT
    assert cancellation_residual(C_t, ref.Gt) < 1e-12
    assert cancellation_residual(D_t, ref.JGt) < 1e-12
    assert cancellation_residual(ref.Cphi, ref.Gphi) < 1e-12     # report 2.1
    # the tilde operators are not trivially zero
    assert np.abs(ref.Gt).max() > 0 and np.abs(ref.JGt).max() > 0


def test_oracle_ker_H2_and_harmonic_space_match(oracle):
    # ker H2: sphere 6, torus 4, genus2 8 in both, principal cosines 1 - 1e-15; Rayleigh
    # quotients equal to 9e-14 (torus 47.5, 96.2 | 2385, 2421; genus2 36.0, 37.0, 76.4, 126.4 |
    # 1403, 1488; sphere 100.1, 124.1)
    dcp, MT, two_g = oracle.dcp, oracle.MT, 2 * oracle.genus
    K_ref = oracle.K_ref
    K = sampled_kernel(dcp, K_ref.shape[1] + 12)
    res = dcp.decompose(random_field(len(oracle.band.T)))
    assert K.shape[1] == K_ref.shape[1] == res.report["ker_H2_dim"] >= two_g
    assert np.all(cosines(K, K_ref, MT) > 1 - 1e-8)
    # Rayleigh-Ritz of the oracle's L_H on the oracle's ker H2 in the M_T inner product (the
    # criterion of the sparse code): same quotients and same 2g-dimensional subspace
    evals, evecs = np.linalg.eigh(K_ref.T @ oracle.ref.L_H @ K_ref)
    quotients = res.report["rayleigh_quotients"]
    np.testing.assert_allclose(quotients, evals[:len(quotients)], rtol=1e-8)
    H = columns(dcp.harmonic_basis())
    assert H.shape[1] == two_g == res.report["harmonic_dim"]
    if two_g:
        c = cosines(H, K_ref @ evecs[:, :two_g], MT)
        assert len(c) == two_g and np.all(c > 1 - 1e-8)
        # The oracle's own "rayleigh" selection takes the Rayleigh quotient in the Euclidean
        # inner product of the field entries (eigh of B^T L_H B, B Euclidean-orthonormal), the
        # sparse code in the M_T one. Equal when all tets have the same volume (Kuhn grids), not
        # on these shells: measured cosines 0.99997 (torus), 0.999997 (genus2).
        H_euclid = m_orthonormal(oracle.ref.harmonic_basis(two_g, "rayleigh"), MT)
        assert np.all(cosines(H, H_euclid, MT) > 0.999)


def test_report_selection_against_rayleigh(oracle):
    """Both selections are 2g-dimensional, M_T-orthonormal and inside ker H2; the Rayleigh
    one minimises the trace of L_H over 2g-frames of ker H2 (Ky Fan) and does not depend on
    the sampled basis, the report's column pick does.

    Measured principal cosines report vs Rayleigh: torus [0.986, 0.585], genus2 [0.999,
    0.924, 0.536, 0.201] (the oracle's report pick vs Rayleigh: [0.978, 0.650], [0.998, 0.954,
    0.705, 0.082]); traces of L_H: Rayleigh 143.6 vs report 1762 (torus), 275.8 vs 3779
    (genus2): the column pick takes in directions of ker H2 with quotients ~2400. Report
    (seed 0) vs report (seeds 1, 2, 20 samples): torus min cosines 0.20, 0.63, genus2 0.12,
    0.05; Rayleigh across seeds: 1 - 4e-16.
    """
    band, MT, two_g, L_H = oracle.band, oracle.MT, 2 * oracle.genus, oracle.ref.L_H
    k = len(band.T)
    ray = oracle.dcp.harmonic_basis()
    rep = ImplicitDecomposer(band, harmonic="report", weights="volume").harmonic_basis()
    assert ray.shape == rep.shape == (two_g, k, 3)
    H_ray, H_rep = columns(ray), columns(rep)
    for H in (H_ray, H_rep):
        np.testing.assert_allclose(H.T @ (MT[:, None] * H), np.eye(two_g), atol=1e-12)
        assert np.all(cosines(H, oracle.K_ref, MT) > 1 - 1e-8)      # inside ker H2
    if two_g == 0:
        return
    assert np.trace(H_ray.T @ L_H @ H_ray) <= np.trace(H_rep.T @ L_H @ H_rep) * (1 + 1e-12)
    moved = []
    for seed in (1, 2):
        other = ImplicitDecomposer(band, seed=seed, samples=20, weights="volume")
        assert np.all(cosines(H_ray, columns(other.harmonic_basis()), MT) > 1 - 1e-8)
        other_rep = ImplicitDecomposer(band, harmonic="report", seed=seed, samples=20,
                                       weights="volume")
        moved.append(cosines(H_rep, columns(other_rep.harmonic_basis()), MT).min())
    assert min(moved) < 1 - 1e-3, moved            # the report's pick depends on the basis


# ================================================================================ 2. default bands
@pytest.fixture(scope="module", params=["torus", "genus2",
                                        pytest.param("wireframe", marks=pytest.mark.slow)])
def default(request):
    """Default band of a built-in shape, its decomposer (default settings: surface weights,
    the kernel remainder in the curl-free part) and one random decomposition; ``MT`` is the
    decomposition's inner product (the level-set area per tet), ``sep`` the decomposer that
    keeps the remainder apart."""
    shape = getattr(meshing.shapes, request.param)()
    band = meshing.tet_band(shape)
    dcp = ImplicitDecomposer(band)
    v = random_field(len(band.T))
    return SimpleNamespace(name=request.param, shape=shape, band=band, dcp=dcp, v=v,
                           res=dcp.decompose(v), MT=dcp.M,
                           sep=ImplicitDecomposer(band, remainder="separate"))


def test_default_band_harmonic_dimension_is_2g(default):
    # measured: torus 8840 tets, ker H2 4, gap 12.5; genus2 14950, 8, 8.9; wireframe 32316,
    # 36, 5.6
    rep, top = default.res.report, default.band.topology
    g = top["genus"]
    assert g == default.shape.genus == rep["genus"]
    assert top["band_betti"] == [1, 2 * g, 1, 0]
    assert rep["harmonic_dim"] == rep["expected_harmonic_dim"] == 2 * g
    assert rep["ker_H2_dim"] >= 2 * g
    assert rep["spectral_gap"] == default.dcp.spectral_gap() > 3
    assert len(rep["rayleigh_quotients"]) == 2 * g + 2
    assert rep["tets"] == len(default.band.T)


def test_default_band_parts_orthogonal_and_sum_to_v(default):
    res, MT, v = default.res, default.MT, default.v
    rep = res.report
    assert rep["orthogonality_residual"] < 1e-10        # measured <= 1.1e-15
    # remainder = v - the other parts by construction: the sum is a contract of the API
    parts = [res.normal, res.curl_free, res.div_free, res.harmonic, res.remainder]
    total = sum(parts)
    assert np.abs(total - v).max() < 1e-12 * np.abs(v).max()
    nv2 = mnorm(v, MT) ** 2
    for i in range(4):                                   # recomputed here, not read
        for j in range(i + 1, 4):
            a, b = parts[i].reshape(-1), parts[j].reshape(-1)
            assert abs(a @ (MT * b)) < 1e-10 * nv2
    perp = default.dcp.perp
    for p in parts[1:]:                  # tangential to the level sets (measured 2.2e-15)
        assert np.abs(perp @ p.reshape(-1)).max() < 1e-12 * np.abs(v).max()
    n = default.dcp.normals                              # the normal part is along n
    assert np.abs(np.cross(res.normal, n)).max() < 1e-12 * np.abs(v).max()
    assert 0 < rep["kernel_remainder"] < 0.05           # measured 0.0025 to 0.016


def test_default_band_harmonic_basis_is_harmonic(default):
    # measured (cancellation residuals, torus / genus2 / wireframe): tangential 9.4e-14,
    # 1.7e-13, 6.3e-14; divergence 1.3e-14, 3.9e-14, 1.2e-14; curl 4.5e-13, 4.6e-13, 7.9e-13;
    # orthonormal to 1.3e-15; other seed 1 - 4e-15
    dcp, MT, band = default.dcp, default.MT, default.band
    two_g = 2 * band.topology["genus"]
    H = columns(dcp.harmonic_basis())
    assert H.shape == (3 * len(band.T), two_g)
    np.testing.assert_allclose(H.T @ (MT[:, None] * H), np.eye(two_g), atol=1e-12)
    assert cancellation_residual(dcp.perp, H) < 1e-12
    assert cancellation_residual((dcp.G_phi.T @ sp.diags(MT)).tocsr(), H) < 1e-10
    assert cancellation_residual(dcp.C_phi, H) < 1e-10
    # another seed and sample count span the same harmonic space (measured 1 - 4e-15)
    other = ImplicitDecomposer(band, seed=7, samples=two_g + 20)
    assert np.all(cosines(H, columns(other.harmonic_basis()), MT) > 1 - 1e-8)
    # the harmonic part of the random field is its M_T-projection on the basis
    h = default.res.harmonic.reshape(-1)
    np.testing.assert_allclose(h, H @ (H.T @ (MT * default.v.reshape(-1))),
                               atol=1e-12 * np.abs(h).max())


def test_default_band_known_answer_recovered(default):
    """v = G_phi f* + M_T^{-1} C_phi^T g* + sum c_i h_i + a n, each term scaled to unit
    M_T-norm, comes back term by term. Measured M_T errors: curl-free 1.2e-14..8.2e-14,
    divergence-free 5.0e-12..1.6e-11 (max-abs relative up to 1.6e-10 on the wireframe: the
    face Laplacian C_phi M_T^{-1} C_phi^T is the worse conditioned solve), harmonic and
    normal <= 2.3e-14; remainder 5e-12..1.6e-11."""
    dcp, MT, band = default.dcp, default.MT, default.band
    k = len(band.T)
    rng = np.random.default_rng(11)
    grad = dcp.G_phi @ rng.standard_normal(len(band.V))
    rot = (dcp.C_phi.T @ rng.standard_normal(dcp.C_phi.shape[0])) / MT
    basis = dcp.harmonic_basis()
    harm = columns(basis) @ rng.standard_normal(len(basis))
    normal = (rng.standard_normal(k)[:, None] * dcp.normals).reshape(-1)
    want = {"curl_free": grad, "div_free": rot, "harmonic": harm, "normal": normal}
    want = {name: w / mnorm(w, MT) for name, w in want.items()}
    res = dcp.decompose(sum(want.values()).reshape(k, 3))
    for name, w in want.items():
        got = getattr(res, name).reshape(-1)
        assert mnorm(got - w, MT) < 1e-8, name
        assert np.abs(got - w).max() < 1e-8 * np.abs(w).max(), name
    assert np.all(res.remainder == 0)          # joined the curl-free part (the default)
    assert res.report["kernel_remainder"] < 1e-8
    # the potentials produce the range parts (the remainder kept apart)
    sep = default.sep.decompose(sum(want.values()).reshape(k, 3))
    assert mnorm(sep.remainder, MT) < 1e-8
    np.testing.assert_allclose(sep.curl_free + sep.remainder, res.curl_free, rtol=0,
                               atol=1e-13 * np.abs(res.curl_free).max())
    assert mnorm(dcp.G_phi @ sep.f - sep.curl_free.reshape(-1), MT) < 1e-12
    assert mnorm(dcp.C_phi.T @ sep.g / MT - sep.div_free.reshape(-1), MT) < 1e-12


def test_default_band_surface_restrictions(default):
    """``surface`` holds the tet values of the tets containing each M0 triangle; they are
    tangent to the triangles (the triangle lies in the level plane of its tet), and the
    curl-free one is exactly the explicit surface gradient of f0 = B_V f on M0 (the projected
    P1 gradient is the gradient of the restriction to the level plane). Measured: normal
    components <= 2.4e-13 of the field (slivers of area 1e-4 of the mean amplify round-off in
    their normals), gradient identity 1.2e-13."""
    band, res = default.band, default.res
    surf, F0, V0 = res.surface, band.F0, band.V0
    assert set(surf) == {"curl_free", "div_free", "harmonic", "f0"}
    n0 = ops.face_normals(V0, F0)
    for name in ("curl_free", "div_free", "harmonic"):
        s = surf[name]
        assert s.shape == (len(F0), 3)
        np.testing.assert_array_equal(s, getattr(res, name)[band.surface.face_tet])
        assert np.abs(np.einsum("ij,ij->i", s, n0)).max() < 1e-11 * np.abs(s).max()
    np.testing.assert_allclose(surf["f0"], band.B_V @ res.f, rtol=0, atol=0)
    # with the remainder kept apart, the curl-free part on M0 is the gradient of f0
    sep = default.sep.decompose(default.v)
    cf0 = sep.surface["curl_free"]
    grad0 = (ops.gradient(V0, F0, len(V0)) @ sep.surface["f0"]).reshape(-1, 3)
    assert np.abs(grad0 - cf0).max() < 1e-10 * np.abs(cf0).max()
    # the kernel remainder that the default adds to it is curl-free on M0 as well (a
    # gradient, never harmonic): measured |C0 r| / (|C0| |r|) <= 1e-13
    rem0 = surf["curl_free"] - cf0
    assert np.abs(rem0).max() > 1e-4 * np.abs(cf0).max()        # not vacuous
    C0 = ops.curl(SimplicialComplex(F0, points=V0), V0)
    assert cancellation_residual(C0, rem0.reshape(-1, 1)) < 1e-10


def test_sphere_default_band_has_no_harmonic_part():
    band = meshing.tet_band(meshing.shapes.sphere())           # resolution 24, 7416 tets
    dcp = ImplicitDecomposer(band)
    v = random_field(len(band.T))
    res = dcp.decompose(v)
    rep = res.report
    assert rep["genus"] == 0 and rep["harmonic_dim"] == rep["expected_harmonic_dim"] == 0
    assert dcp.harmonic_basis().shape == (0, len(band.T), 3)
    assert not res.harmonic.any()
    assert rep["orthogonality_residual"] < 1e-10
    np.testing.assert_allclose(res.normal + res.curl_free + res.div_free + res.remainder, v,
                               rtol=0, atol=1e-12 * np.abs(v).max())
    # ker H2 is not trivial on this band (measured dimension 6, against 0 on most sphere
    # bands): what is left of v in it is the remainder, measured 1.9% of |v|
    assert rep["ker_H2_dim"] > 0
    assert 0 < rep["kernel_remainder"] < 0.05


def test_decompose_implicit_one_shot():
    band = torus_shell_band()
    centroids = band.V[band.T].mean(axis=1)

    def field(p):
        return np.stack([np.sin(p[:, 1]), p[:, 0] * p[:, 2], np.cos(p[:, 0])], axis=1)

    res = decompose_implicit(band, field)
    want = ImplicitDecomposer(band).decompose(field(centroids))
    for name in ("normal", "curl_free", "div_free", "harmonic", "remainder"):
        np.testing.assert_allclose(getattr(res, name), getattr(want, name), rtol=0,
                                   atol=1e-13 * np.abs(field(centroids)).max())
    rnd = decompose_implicit(band)                               # v=None: random, seed 0
    np.testing.assert_allclose(rnd.normal + rnd.curl_free + rnd.div_free + rnd.harmonic
                               + rnd.remainder, random_field(len(band.T)), atol=1e-12)


def test_input_field_not_mutated():
    band = torus_shell_band()
    v = random_field(len(band.T))
    v.setflags(write=False)
    keep = v.copy()
    ImplicitDecomposer(band).decompose(v)
    np.testing.assert_array_equal(v, keep)


# ================================================================================ 3. genus 0
# (convergence under refinement: tests/test_implicit_convergence.py)
def test_genus0_band_with_trivial_ker_H2_decomposes():
    """Regression: the rank of the sampled P_H fields is counted relative to the inputs, so a
    trivial ker H2 (round-off samples, 5.7e-15 of the input here) gives dimension 0."""
    band = meshing.tet_band(meshing.shapes.sphere(), resolution=8)    # 828 tets
    dcp = ImplicitDecomposer(band, max_samples=24)
    # ker H2 is trivial here: P_H of random fields is round-off (measured 5.7e-15)
    assert sampled_kernel(dcp, 12).shape[1] == 0
    res = dcp.decompose(random_field(len(band.T)))
    assert res.report["ker_H2_dim"] == res.report["harmonic_dim"] == 0
    assert res.report["kernel_remainder"] < 1e-8
    assert res.report["orthogonality_residual"] < 1e-10


# ================================================================================ 4. bad input
def test_band_not_homotopic_to_level_set_refused():
    # the whole box around a sphere: band Betti [1, 0, 0, 0], level set [1, 0, 1]
    V, T = P.kuhn_grid((7, 7, 7), (-1.5,) * 3, (1.5,) * 3)
    values = np.linalg.norm(V, axis=1) - 1.0
    with pytest.raises(TopologyError, match="not homotopy-equivalent"):
        meshing.band_from_arrays(V, T, values)
    band = meshing.band_from_arrays(V, T, values, check=False)
    with pytest.raises(TopologyError, match="not homotopy-equivalent"):
        ImplicitDecomposer(band)


def test_bad_fields_refused():
    band = torus_shell_band()
    dcp = ImplicitDecomposer(band)
    k = len(band.T)
    with pytest.raises(ValueError, match=rf"shape \({k}, 3\)"):
        dcp.decompose(np.zeros((k + 1, 3)))
    with pytest.raises(ValueError, match=rf"shape \({k}, 3\)"):
        dcp.decompose(np.zeros(3 * k))
    v = random_field(k)
    v[5, 2] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        dcp.decompose(v)
    v[5, 2] = np.inf
    with pytest.raises(ValueError, match="inf"):
        dcp.decompose(v)
    with pytest.raises(ValueError, match="real"):
        dcp.decompose(np.zeros((k, 3), dtype=complex))
    with pytest.raises(ValueError, match="real"):
        dcp.decompose(np.zeros((k, 3), dtype=bool))


def test_vanishing_level_set_gradient_refused():
    V, T = P.single_tet()
    with pytest.raises(ValueError, match="grad phi vanishes in 1 tet"):
        iop.level_set_normals(V, T, np.full(len(V), 0.5))
    # a two-layer torus shell whose outer layer has phi = 1 at every vertex: the band passes
    # the topology check (the level set lies in the inner layer) but grad phi = 0 outside
    n_major, n_minor = 8, 4
    V, T = P.thick_torus(n_major=n_major, n_minor=n_minor, n_layers=2)
    layer = np.arange(len(V)) % 3
    band = meshing.band_from_arrays(V, T, np.where(layer == 0, -1.0, 1.0))
    assert band.topology["passed"]
    with pytest.raises(ValueError, match="grad phi vanishes"):
        ImplicitDecomposer(band)


def test_unknown_harmonic_method_refused():
    with pytest.raises(ValueError, match="harmonic must be 'rayleigh' or 'report'"):
        ImplicitDecomposer(torus_shell_band(), harmonic="bogus")


# ================================================================================ 5. extrapolators
def test_sparse_extrapolators_match_the_oracle_and_ignore_the_shift():
    """Lambda_V f0 (one solve with the sparse factor of A_V^T A_V) and the field of
    Lambda_F g0 (one sparse KKT factor, constraint rows in a tangent frame, shifted by 1e-10
    on the blocks where the report's K~ is singular, plus refinement) against the dense
    transcription; the shift must not change the output. Measured on the torus shell:
    2e-15 / 5e-13 and shift 1e-8 vs 1e-10: 7e-15."""
    band = torus_shell_band()
    ref = ReferenceImplicit(band.V, band.T, band.values - band.level, band.surface)
    dcp = ImplicitDecomposer(band)
    rng = np.random.default_rng(3)
    f0 = rng.standard_normal(len(band.V0))
    g0 = rng.standard_normal(band.B_F.shape[0])

    def rel(a, b):
        return np.linalg.norm(a - b) / np.linalg.norm(b)

    assert rel(dcp.extrapolate_vertex(f0), ref.Lambda_V @ f0) < 1e-10
    W = sp.diags(1.0 / dcp.mass["M_T"]) @ dcp.C_phi.T
    out = W @ dcp.extrapolate_edge(g0)
    assert rel(out, ref.JGt @ g0) < 1e-8
    other = ImplicitDecomposer(band, edge_shift=1e-8)
    assert rel(W @ other.extrapolate_edge(g0), out) < 1e-10
    # columns at once give the same as one by one
    G0 = rng.standard_normal((len(g0), 2))
    np.testing.assert_allclose(W @ dcp.extrapolate_edge(G0)[:, 1],
                               W @ dcp.extrapolate_edge(G0[:, 1]), rtol=1e-10, atol=1e-12)


# ============================================================ sampling of ker H2 (speed)
def test_harmonic_space_independent_of_the_sampling(default):
    """The sampling of ker H2 (uniform draws, rounds grown by a quarter then topped up to
    dim ker H2 + SAMPLE_MARGIN, solves stopped at SAMPLE_TARGET) is an implementation detail:
    other seeds and another first batch give the same ker H2, the same harmonic space (1 -
    cos < 1e-12) and the same parts to 1e-8. Measured on the default bands: 1 - cos <= 4e-16,
    parts within 1e-10."""
    from hodge import implicit as implicit_module

    dcp, MT = default.dcp, default.MT
    H = columns(dcp.harmonic_basis())
    kern = dcp._kernel
    assert kern["Q"].shape[1] == kern["dim"]
    for kw in ({"seed": 3}, {"seed": 11, "samples": 5}):
        other = ImplicitDecomposer(default.band, **kw)
        assert other._kernel["dim"] == kern["dim"]
        c = cosines(H, columns(other.harmonic_basis()), MT)
        assert len(c) == H.shape[1] and 1 - c.min() < 1e-12
        # the kernels themselves agree (the whole of ker H2, not only its 2g lowest modes)
        ck = cosines(kern["Q"], other._kernel["Q"], MT)
        assert 1 - ck.min() < 1e-10
        res = other.decompose(default.v)
        for part in ("curl_free", "div_free", "harmonic"):
            ref = getattr(default.res, part)
            assert np.abs(getattr(res, part) - ref).max() <= 1e-8 * np.abs(default.v).max()
    # enough oversampling: the last round leaves SAMPLE_MARGIN columns beyond the kernel
    assert implicit_module.SAMPLE_MARGIN >= 4


def test_rayleigh_matrices_match_the_assembled_L_H(default):
    """Q^T L_H Q and Q^T M_T Q from the factors of L_H over row blocks (no assembled L_H, no
    6e6 x d temporary at 1e6 tets) equal the products with the assembled matrices, whatever
    the block size."""
    dcp = default.dcp
    Q = dcp._kernel["Q"]
    L = Q.T @ (dcp.L_H @ Q)
    MQ = Q.T @ (dcp.mass["M_T"][:, None] * Q)
    for rows in (1 << 18, 1000, 7):
        A, B = dcp._rayleigh_matrices(Q, rows=rows)
        assert np.abs(A - L).max() <= 1e-12 * np.abs(L).max()
        assert np.abs(B - MQ).max() <= 1e-12 * np.abs(MQ).max()
    assert np.allclose(np.diag(L), dcp._kernel["LQ_diag"], rtol=1e-12)


def test_range_shift_changes_no_output(default, monkeypatch):
    """The range factors are shifted by RANGE_SHIFT = 1e-12 (L_F: one refinement step fewer
    per solve than PSDSolver's default 1e-10) and GRAD_SHIFT = 1e-14 (L_phi: one step per
    sample of ker H2 instead of two): the refinement converges to the same solution, so the
    parts, ker H2, the harmonic space and the Rayleigh quotients do not depend on them.
    Measured on the torus and genus-2 default bands: parts within 1e-13 of max |v|,
    1 - cos < 1e-14; on the wireframe at 3e5 tets GRAD_SHIFT 1e-14 against 1e-12: parts
    within 1.3e-12, Ritz values within 3e-12 relative, 1 - cos 1.6e-15."""
    from hodge import implicit as implicit_module

    assert implicit_module.RANGE_SHIFT == 1e-12
    assert implicit_module.GRAD_SHIFT == 1e-14
    monkeypatch.setattr(implicit_module, "RANGE_SHIFT", 1e-10)
    monkeypatch.setattr(implicit_module, "GRAD_SHIFT", 1e-10)
    other = ImplicitDecomposer(default.band)
    res = other.decompose(default.v)
    top = np.abs(default.v).max()
    for part in ("normal", "curl_free", "div_free", "harmonic"):
        assert np.abs(getattr(res, part) - getattr(default.res, part)).max() <= 1e-10 * top
    assert other._kernel["dim"] == default.dcp._kernel["dim"]
    c = cosines(columns(default.dcp.harmonic_basis()), columns(other.harmonic_basis()),
                default.MT)
    assert len(c) == 2 * default.dcp.genus and 1 - c.min() < 1e-12
    rq = np.asarray(res.report["rayleigh_quotients"])
    assert np.allclose(rq, default.res.report["rayleigh_quotients"], rtol=1e-9)
    # and the default is what makes the divergence-free solves one step shorter
    assert default.res.report["refinement_steps"]["rot"] < \
        res.report["refinement_steps"]["rot"]


def test_compiled_rot_solves_change_no_output(default, monkeypatch):
    """Large bands solve with L_F by the compiled block solve (COMPILED_ROT_MIN_FACES; the
    default bands here are below it and keep CHOLMOD's): forced on a default band, the same
    parts, ker H2, harmonic space and Rayleigh quotients as with CHOLMOD's solves."""
    from dec import kernels
    from hodge import implicit as implicit_module

    if not kernels.AVAILABLE or default.dcp._solve_rot.backend != "cholmod":
        pytest.skip("needs numba and CHOLMOD")
    assert not default.dcp._solve_rot.compiled             # below the size: CHOLMOD's
    monkeypatch.setattr(implicit_module, "COMPILED_ROT_MIN_FACES", 0)
    other = ImplicitDecomposer(default.band)
    assert other._solve_rot.compiled and not other._solve_grad.compiled
    res = other.decompose(default.v)
    top = np.abs(default.v).max()
    for part in ("normal", "curl_free", "div_free", "harmonic"):
        assert np.abs(getattr(res, part) - getattr(default.res, part)).max() <= 1e-11 * top
    assert other._kernel["dim"] == default.dcp._kernel["dim"]
    c = cosines(columns(default.dcp.harmonic_basis()), columns(other.harmonic_basis()),
                default.MT)
    assert len(c) == 2 * default.dcp.genus and 1 - c.min() < 1e-12
    assert np.allclose(res.report["rayleigh_quotients"],
                       default.res.report["rayleigh_quotients"], rtol=1e-10)
    assert res.report["harmonic_status"] == "PASS"


def test_grad_shift_makes_the_samples_one_step(default):
    """With GRAD_SHIFT the L_phi solves of the ker H2 samples stop after one refinement
    step (their residual target SAMPLE_TARGET is reached at once), the L_F ones after two;
    the residual each reached is below SAMPLE_TARGET (the solver raises above its rtol)."""
    from hodge import implicit as implicit_module

    dcp = ImplicitDecomposer(default.band)
    seen = {}
    for name in ("curl_free", "div_free"):
        solver = dcp.range_solver(name)
        orig = solver.solve

        def spy(b, scale=None, target=None, _orig=orig, _solver=solver, _name=name, **kw):
            x = _orig(b, scale=scale, target=target, **kw)
            if target == implicit_module.SAMPLE_TARGET:
                seen.setdefault(_name, []).append((_solver.last_steps,
                                                   _solver.last_residual))
            return x

        solver.solve = spy
    assert dcp._kernel["dim"] == default.dcp._kernel["dim"]
    assert seen["curl_free"] and {s for s, _ in seen["curl_free"]} == {1}
    assert seen["div_free"] and {s for s, _ in seen["div_free"]} == {2}
    for name in seen:
        assert max(r for _, r in seen[name]) <= implicit_module.SAMPLE_TARGET


def test_rayleigh_count_is_measured_over_all_of_ker_H2(default, monkeypatch):
    """The Rayleigh count is the number of the d = dim ker H2 Ritz values (all of them, not
    the 2g kept) below the threshold, so it can come out as any number from 0 to d: a
    threshold between the k-th and (k+1)-th measured value gives k, and the certificate
    FAILs for every k != 2g."""
    from hodge import implicit as implicit_module

    rho = np.sort(default.dcp._kernel["rho"])
    d, two_g = default.dcp._kernel["dim"], 2 * default.dcp.genus
    assert len(rho) == d > two_g
    assert rho[two_g - 1] < implicit_module.RAYLEIGH_THRESHOLD < rho[two_g]
    for k in (two_g - 1, two_g + 1, d):
        thr = 0.5 * (rho[k - 1] + rho[k]) if k < d else 2 * rho[-1]
        monkeypatch.setattr(implicit_module, "RAYLEIGH_THRESHOLD", thr)
        dcp = ImplicitDecomposer(default.band, cross_check=False)
        check = next(c for c in dcp.certificate.checks if c.name.startswith("Rayleigh"))
        assert check.value == k and not check.passed
        assert not dcp.certificate.passed
