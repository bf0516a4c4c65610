"""Band operators of report Section 2.1-2.3: structural identities to round-off."""

import numpy as np
import pytest

from dec import SimplicialComplex
from dec import primitives as P
from hodge import implicit_operators as io


def shell(phi_fn, n=14, lo=-1.6, hi=1.6, width=0.35):
    V, T = P.kuhn_grid((n, n, n), (lo,) * 3, (hi,) * 3)
    phi = phi_fn(V)
    keep = np.abs(phi[T]).max(axis=1) < width
    T = T[keep]
    used = np.unique(T)
    remap = np.full(len(V), -1)
    remap[used] = np.arange(len(used))
    return V[used], remap[T], phi[used]


def sphere_sdf(X):
    return np.linalg.norm(X, axis=1) - 1.0


def torus_sdf(X):
    return np.hypot(np.hypot(X[:, 0], X[:, 1]) - 1.0, X[:, 2]) - 0.4


@pytest.fixture(params=["sphere", "torus"])
def band(request):
    fn = sphere_sdf if request.param == "sphere" else torus_sdf
    V, T, phi = shell(fn)
    sc = SimplicialComplex(T, points=V)
    n = io.level_set_normals(V, T, phi)
    faces = io.interior_faces(sc, V)
    return V, T, phi, sc, n, faces


def rel(A, B):
    return abs(A @ B).max() / (abs(A).max() * abs(B).max())


def test_gradient_exact_on_linear_functions(band):
    V, T, *_ = band
    G = io.gradient_3d(V, T, len(V))
    a = np.array([0.3, -1.1, 2.0])
    g = (G @ (V @ a + 0.7)).reshape(-1, 3)
    assert np.abs(g - a).max() < 1e-12 * np.abs(a).max()
    np.testing.assert_allclose(io.tet_volumes(V, T).sum(),
                               io.masses(V, T, band[5])["M_V"].sum(), rtol=1e-13)


def test_curl_identities(band):
    V, T, phi, sc, n, faces = band
    G = io.gradient_3d(V, T, len(V))
    Gphi = io.projector(n) @ G
    Cphi, tau = io.tangential_curl(faces, V, phi, len(T))
    C3 = io.curl_3d(faces, len(T))
    assert rel(Cphi, Gphi) < 1e-13                 # C_phi G_phi = 0 (report 2.1)
    assert rel(C3, G) < 1e-13                      # the 3D curl of a gradient vanishes
    # tau is tangent to the face and to the level sets on both sides
    assert np.abs(np.einsum("ij,ij->i", tau, faces.normal)).max() < 1e-12
    for t in (faces.t1, faces.t2):
        assert np.abs(np.einsum("ij,ij->i", tau, n[t])).max() < 1e-10


def test_rotated_fields_are_tangential(band):
    V, T, phi, sc, n, faces = band
    N = io.normal_operator(n)
    Cphi, _ = io.tangential_curl(faces, V, phi, len(T))
    M = io.masses(V, T, faces)
    rng = np.random.default_rng(0)
    w = (Cphi.T @ rng.standard_normal(len(faces))) / M["M_T"]      # M_T^{-1} C_phi^T g
    assert np.abs(N @ w).max() < 1e-13 * np.abs(w).max()
    J = io.corner_rotated_gradient(V, T, n) @ rng.standard_normal(4 * len(T))
    assert np.abs(N @ J).max() < 1e-13 * np.abs(J).max()
    P_ = io.projector(n)
    u = rng.standard_normal(3 * len(T))
    assert np.abs(N @ (P_ @ u)).max() < 1e-13 * np.abs(u).max()
    np.testing.assert_allclose(P_ @ (P_ @ u), P_ @ u, atol=1e-14 * np.abs(u).max())


def test_continuity_operator_kernel(band):
    V, T, phi, sc, n, faces = band
    K = io.continuity(faces, T)
    f = np.random.default_rng(1).standard_normal(len(V))
    assert np.abs(K @ f[T].reshape(-1)).max() == 0.0          # continuous corners: exactly 0
    g = f[T].reshape(-1).copy()
    g[5] += 1.0                                                # a jump at one corner
    assert np.abs(K @ g).max() == pytest.approx(1.0, rel=1e-12)
    # K is the signed incidence of the graph whose nodes are corners and whose edges join
    # neighbouring corners, so dim ker K = number of components of that graph; it must be |V|
    # (the kernel is exactly the continuous fields: the star of each vertex is connected
    # through faces in a manifold band)
    from scipy.sparse.csgraph import connected_components

    A = (abs(K).T @ abs(K)).tocsr()
    ncomp, _ = connected_components(A, directed=False)
    assert ncomp == len(V)


def test_masses_positive_and_normalised(band):
    V, T, phi, sc, n, faces = band
    M = io.masses(V, T, faces)
    assert all((m > 0).all() for m in M.values())
    assert M["M_T_star"].sum() == pytest.approx(1.0, rel=1e-14)


def test_zero_gradient_refused():
    V, T = P.kuhn_grid((2, 2, 2))
    with pytest.raises(ValueError, match="grad phi vanishes"):
        io.level_set_normals(V, T, np.ones(len(V)))
