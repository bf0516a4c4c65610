"""Explicit Helmholtz-Hodge decomposition (report Section 1): orthogonality, reconstruction,
known answers, harmonic dimension 2g, convergence under refinement, bad input."""

import numpy as np
import pytest

from dec import SimplicialComplex, TopologyError
from dec import primitives as P
from hodge import Decomposer, decompose
from hodge import operators as ops


def random_tangent_field(V, F, seed=0):
    rng = np.random.default_rng(seed)
    v = rng.standard_normal((len(F), 3))
    n = ops.face_normals(V, F)
    return v - np.einsum("ij,ij->i", v, n)[:, None] * n


MESHES = {
    "sphere": (lambda: P.icosphere(3), 0),
    "torus": (lambda: P.torus(), 1),
    "genus2": (lambda: P.genus_surface(2), 2),
    "genus3": (lambda: P.genus_surface(3), 3),
    "genus10": (lambda: P.genus_surface(10, resolution=1), 10),
}


@pytest.mark.parametrize("div_free", ["complement", "solve"])
@pytest.mark.parametrize("name", sorted(MESHES))
def test_random_field_parts_orthogonal_and_sum(name, div_free):
    build, genus = MESHES[name]
    V, F = build()
    v = random_tangent_field(V, F)
    res = decompose(V, F, v, div_free=div_free)
    rep = res.report
    assert rep["div_free_from"] == div_free
    assert rep["genus"] == genus
    assert rep["expected_harmonic_dim"] == rep["harmonic_dim"] == 2 * genus
    assert rep["betti"] == [1, 2 * genus, 1]
    assert rep["orthogonality_residual"] < 1e-10
    assert rep["reconstruction_residual"] < 1e-12
    np.testing.assert_allclose(res.curl_free + res.div_free + res.harmonic, v,
                               atol=1e-12 * np.abs(v).max())
    # the remainder lies in the 2g-dimensional harmonic space found from the generators
    assert rep["harmonic_residual"] < 1e-8
    if genus == 0:
        assert np.abs(res.harmonic).max() < 1e-8 * np.abs(v).max()
    assert set(rep["timings"]) >= {"operators", "factor_L_V", "solve"}
    # the edge Laplacian is factored only when its solve is asked for
    assert ("factor_L_E" in rep["timings"]) == (div_free == "solve")
    if div_free == "complement":
        assert rep["complement_residual"] < 1e-10
        assert res.lazy_potentials == ["g"]
    # g, solved now if it was not: JG_E g is the divergence-free part
    jg = (res_op := Decomposer(V, F)).JG_E @ res.g
    np.testing.assert_allclose(jg.reshape(-1, 3), res.div_free,
                               atol=1e-9 * np.abs(v).max())
    assert res.lazy_potentials == [] and res_op is not None


@pytest.mark.parametrize("name", ["torus", "genus2"])
def test_div_free_complement_equals_edge_solve(name):
    """The divergence-free part as x - G_V f - H c equals JG_E g from the edge solve, and so do
    the other parts and the potentials, to round-off."""
    V, F = MESHES[name][0]()
    v = random_tangent_field(V, F, seed=3)
    a = Decomposer(V, F).decompose(v)
    b = Decomposer(V, F, div_free="solve").decompose(v)
    scale = np.abs(v).max()
    for part in ("curl_free", "div_free", "harmonic"):
        np.testing.assert_allclose(a.parts[part], b.parts[part], atol=1e-11 * scale)
    np.testing.assert_allclose(a.f, b.f, atol=1e-11 * np.abs(b.f).max())
    np.testing.assert_allclose(a.g, b.g, atol=1e-10 * np.abs(b.g).max())
    np.testing.assert_allclose(a.report["harmonic_coefficients"],
                               b.report["harmonic_coefficients"], atol=1e-11 * scale)


def test_div_free_mode_checked():
    V, F = P.torus()
    with pytest.raises(ValueError, match="div_free must be one of"):
        Decomposer(V, F, div_free="edge")


def test_known_answer_recovered():
    V, F = P.genus_surface(2)
    dcp = Decomposer(V, F)
    rng = np.random.default_rng(5)
    f_star = rng.standard_normal(len(V))
    g_star = rng.standard_normal(dcp.complex.n_simplices(1))
    H = dcp.harmonic_basis()
    c_star = rng.standard_normal(len(H))
    gf = (dcp.G_V @ f_star).reshape(-1, 3)
    jg = (dcp.JG_E @ g_star).reshape(-1, 3)
    h = np.tensordot(c_star, H, axes=1)
    res = dcp.decompose(gf + jg + h)
    for got, want in ((res.curl_free, gf), (res.div_free, jg), (res.harmonic, h)):
        assert np.abs(got - want).max() < 1e-8 * np.abs(want).max()
    np.testing.assert_allclose(res.report["harmonic_coefficients"], c_star, rtol=1e-8)
    # potentials agree up to a constant
    assert np.ptp(res.f - f_star) < 1e-8 * np.ptp(f_star)
    assert np.ptp(res.g - g_star) < 1e-8 * np.ptp(g_star)


def test_factors_reused_for_further_fields():
    V, F = P.torus()
    dcp = Decomposer(V, F)
    dcp.decompose(random_tangent_field(V, F, 1))
    factor = dcp._solver_V
    t_factor = dcp.timings["factor_L_V"]
    res2 = dcp.decompose(random_tangent_field(V, F, 2))
    assert dcp._solver_V is factor and dcp.timings["factor_L_V"] == t_factor
    assert res2.report["orthogonality_residual"] < 1e-10


def test_harmonic_basis_orthonormal_harmonic_and_tree_independent():
    V, F = P.genus_surface(3)
    a = Decomposer(V, F)
    Ha = a.harmonic_basis().reshape(6, -1)
    M = a.M_X
    np.testing.assert_allclose(Ha @ (M @ Ha.T), np.eye(6), atol=1e-12)
    assert np.abs(a.D @ Ha.T).max() < 1e-10 * np.abs(a.D).max() * np.abs(Ha).max()
    assert np.abs(a.C @ Ha.T).max() < 1e-10 * np.abs(a.C).max() * np.abs(Ha).max()
    b = Decomposer(V, F, tree="mst")
    Hb = b.harmonic_basis().reshape(6, -1)
    # principal angles between the two spans: singular values of Ha M Hb^T are cosines
    cosines = np.linalg.svd(Ha @ (M @ Hb.T), compute_uv=False)
    assert np.all(cosines > 1 - 1e-10)


def test_several_components_each_with_its_genus():
    V1, F1 = P.torus(n_major=16, n_minor=8)
    V2, F2 = P.genus_surface(2)
    V3, F3 = P.icosphere(2)
    V = np.vstack([V1, V2 + 5.0, V3 - 5.0])
    F = np.vstack([F1, F2 + len(V1), F3 + len(V1) + len(V2)])
    res = decompose(V, F, random_tangent_field(V, F, 4))
    rep = res.report
    assert rep["components"] == 3 and sorted(rep["component_genera"]) == [0, 1, 2]
    assert rep["harmonic_dim"] == 6
    assert rep["orthogonality_residual"] < 1e-10 and rep["reconstruction_residual"] < 1e-12
    assert rep["harmonic_residual"] < 1e-8


def test_inconsistent_orientation_is_repaired_and_reported():
    V, F = P.torus()
    Fbad = F.copy()
    Fbad[1::7] = Fbad[1::7, ::-1]     # face 0 keeps its orientation
    dcp = Decomposer(V, Fbad)
    assert dcp.reoriented_faces == len(F[1::7])
    np.testing.assert_array_equal(SimplicialComplex(dcp.F).orientation,
                                  SimplicialComplex(F).orientation)


# ---------------------------------------------------------------- convergence


def _sphere_fields(V, F):
    c = V[F].mean(axis=1)
    n = ops.face_normals(V, F)

    def tangent(w):
        return w - np.einsum("ij,ij->i", w, n)[:, None] * n

    x, y, z = c.T
    grad_f = tangent(np.stack([y + 2 * x, x, 3 * z**2], axis=1))        # f = xy + x^2 + z^3
    grad_g = tangent(np.stack([z, -2 * y * z, x - y**2], axis=1))      # g = xz - y^2 z
    rot_g = np.cross(n, grad_g)
    return grad_f, rot_g


def _torus_fields(V, F, R, r):
    c = V[F].mean(axis=1)
    n = ops.face_normals(V, F)

    def tangent(w):
        return w - np.einsum("ij,ij->i", w, n)[:, None] * n

    x, y, z = c.T
    rho = np.hypot(x, y)
    e_phi = np.stack([-y / rho, x / rho, np.zeros_like(x)], axis=1)
    h1 = tangent(e_phi / rho[:, None])            # = grad(phi): harmonic on the torus
    h2 = np.cross(n, h1)                          # = e_theta / rho up to sign: harmonic
    grad_f = tangent(np.stack([y, x + z, y], axis=1))                  # f = xy + yz
    rot_g = np.cross(n, tangent(np.stack([2 * x, np.zeros_like(x), np.ones_like(x)], axis=1)))
    return grad_f, rot_g, h1, h2


def _rate(hs, errs):
    return np.polyfit(np.log(hs), np.log(errs), 1)[0]


def _mnorm(dcp, w):
    x = w.reshape(-1)
    return float(np.sqrt(x @ (dcp.M_X @ x)))


def test_convergence_sphere_gradient_and_rotated_gradient():
    hs, e_grad, e_rot = [], [], []
    for level in (2, 3, 4):
        V, F = P.icosphere(level)
        grad_f, rot_g = _sphere_fields(V, F)
        dcp = Decomposer(V, F)
        res = dcp.decompose(grad_f + rot_g)
        hs.append(np.mean(np.linalg.norm(V[F[:, 1]] - V[F[:, 0]], axis=1)))
        e_grad.append(_mnorm(dcp, res.curl_free - grad_f) / _mnorm(dcp, grad_f))
        e_rot.append(_mnorm(dcp, res.div_free - rot_g) / _mnorm(dcp, rot_g))
    # face-constant fields vs the smooth field at centroids: the L2 error is O(h) (piecewise
    # constant approximation; the discrete parts converge at least that fast). Measured slope
    # 1.01 over icosphere levels 2-5.
    for errs in (e_grad, e_rot):
        assert errs[0] > errs[1] > errs[2]
        rate = _rate(hs, errs)
        assert 0.85 < rate < 1.3, (rate, errs)      # measured 1.01


def test_convergence_torus_with_harmonic_parts():
    R, r = 1.0, 0.4
    hs, errs = [], {"grad": [], "rot": [], "harm": []}
    for n in (16, 32, 64):
        V, F = P.torus(R=R, r=r, n_major=2 * n, n_minor=n)
        grad_f, rot_g, h1, h2 = _torus_fields(V, F, R, r)
        h = 0.7 * h1 - 1.3 * h2
        dcp = Decomposer(V, F)
        res = dcp.decompose(grad_f + rot_g + h)
        hs.append(np.mean(np.linalg.norm(V[F[:, 1]] - V[F[:, 0]], axis=1)))
        errs["grad"].append(_mnorm(dcp, res.curl_free - grad_f) / _mnorm(dcp, grad_f))
        errs["rot"].append(_mnorm(dcp, res.div_free - rot_g) / _mnorm(dcp, rot_g))
        errs["harm"].append(_mnorm(dcp, res.harmonic - h) / _mnorm(dcp, h))
    for key, e in errs.items():
        assert e[0] > e[1] > e[2], (key, e)
        rate = _rate(hs, e)
        assert 0.85 < rate < 1.3, (key, rate, e)    # measured 1.00


# ---------------------------------------------------------------- bad input


def test_open_mesh_decomposed_with_loop_count():
    """Open meshes were refused before the boundary-aware decomposition (tests/
    test_boundary.py); now the loops are counted and b1 = 2g + b - 1 harmonic fields found."""
    V, F = P.torus()
    rep = Decomposer(V, F[1:]).decompose(random_tangent_field(V, F[1:])).report
    assert rep["boundary_loops"] == 1 and rep.harmonic_dim == 2 and rep.passed
    holes = [0, 100, 200]                       # three faces with no common vertex
    assert len(np.unique(F[holes])) == 9
    F3 = np.delete(F, holes, axis=0)
    rep = Decomposer(V, F3).decompose(random_tangent_field(V, F3)).report
    assert rep["boundary_loops"] == 3 and rep.harmonic_dim == 4 and rep.passed


def test_non_manifold_and_non_orientable_refused():
    V1, F1 = P.icosphere(1)
    # two spheres glued at one vertex: a pinch point
    F = np.vstack([F1, np.where(F1 == 0, 0, F1 + len(V1) - 1)])
    V = np.vstack([V1, V1[1:] + [2.0, 0, 0]])
    with pytest.raises(TopologyError, match="pinch point"):
        Decomposer(V, F)
    Vk, Fk = P.klein_bottle()
    with pytest.raises(TopologyError, match="not orientable"):
        Decomposer(Vk, Fk)


def test_degenerate_triangle_refused():
    V, F = P.torus()
    V = V.copy()
    a, b, c = F[10]
    V[c] = 0.5 * (V[a] + V[b])         # face 10 collapses to a segment
    with pytest.raises(ValueError, match="degenerate"):
        Decomposer(V, F)


def test_bad_fields():
    V, F = P.torus()
    dcp = Decomposer(V, F)
    with pytest.raises(ValueError, match=r"shape \(576, 3\)"):
        dcp.decompose(np.zeros((10, 3)))
    v = random_tangent_field(V, F)
    v[3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        dcp.decompose(v)
    with pytest.raises(ValueError, match="real"):
        dcp.decompose(np.zeros((len(F), 3), dtype=complex))
    # a non-tangent field is projected, with a warning; the report says by how much
    w = random_tangent_field(V, F) + 0.1 * ops.face_normals(V, F)
    with pytest.warns(UserWarning, match="not tangent"):
        res = dcp.decompose(w)
    assert res.report["normal_component"] > 1e-3
    assert res.report["reconstruction_residual"] < 1e-12


def test_inputs_not_mutated():
    V, F = P.torus()
    v = random_tangent_field(V, F)
    copies = V.copy(), F.copy(), v.copy()
    decompose(V, F, v)
    for a, b in zip((V, F, v), copies, strict=True):
        np.testing.assert_array_equal(a, b)
