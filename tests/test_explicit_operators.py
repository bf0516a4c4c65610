"""Operators of report Section 1.1: exact values on tiny meshes, identities to round-off."""

import igl
import numpy as np
import pytest
import scipy.sparse as sp

from dec import SimplicialComplex
from dec import primitives as P
from hodge import operators as ops
from hodge.explicit import Decomposer


def operators(V, F):
    sc = SimplicialComplex(F, points=V)
    G = ops.gradient(V, F, len(V))
    M = ops.face_mass(V, F)
    C = ops.curl(sc, V)
    JG = sp.diags(1.0 / M.diagonal()) @ C.T
    return sc, G, M, C, JG.tocsr()


def rel(A, B):
    A, B = sp.csr_matrix(A), sp.csr_matrix(B)
    scale = max(abs(A).max(), abs(B).max(), 1e-300)
    return abs(A - B).max() / scale


def test_single_right_triangle_exact():
    V, F = P.single_triangle()
    sc, G, M, C, JG = operators(V, F)
    # grad of hat functions: (-1,-1,0), (1,0,0), (0,1,0)
    np.testing.assert_array_equal(G.toarray(), [[-1, 1, 0], [-1, 0, 1], [0, 0, 0]])
    np.testing.assert_array_equal(M.diagonal(), [0.5, 0.5, 0.5])
    # edges (0,1), (0,2), (1,2) with vectors (1,0,0), (0,1,0), (-1,1,0); signs of d = [1,-1,1]
    np.testing.assert_array_equal(C.toarray(), [[1, 0, 0], [0, -1, 0], [-1, 1, 0]])
    np.testing.assert_array_equal(JG.toarray(), 2 * C.toarray().T)
    np.testing.assert_allclose(ops.rotated_edge_gradient(sc, V, F).toarray(), JG.toarray(),
                               atol=1e-15)
    L_V = (G.T @ M @ G).toarray()
    # cotan Laplacian of the unit right triangle
    np.testing.assert_allclose(L_V, [[1, -0.5, -0.5], [-0.5, 0.5, 0], [-0.5, 0, 0.5]],
                               atol=1e-15)
    np.testing.assert_allclose(L_V, -igl.cotmatrix(V, F).toarray(), atol=1e-15)


def test_two_triangles_curl_of_gradient_and_exact_L_E():
    V, F = P.two_triangles()
    sc, G, _M, C, JG = operators(V, F)
    CG = (C @ G).toarray()
    E = sc.simplices(1).tolist()
    inner = E.index([1, 2])
    # C G vanishes on the interior edge (tangent continuity); on boundary edges C is one-sided
    assert np.abs(CG[inner]).max() < 1e-15
    f = np.array([0.3, -1.2, 2.0, 0.7])
    u = (G @ f).reshape(2, 3)
    e = V[2] - V[1]
    assert u[0] @ e == pytest.approx(u[1] @ e, abs=1e-15)
    L_E = (C @ JG).toarray()
    # interior edge: |e|^2 (1/a1 + 1/a2) = 2 * (2 + 2) = 8
    assert L_E[inner, inner] == pytest.approx(8.0, abs=1e-14)


@pytest.mark.parametrize("mesh", ["sphere", "torus", "genus3", "right_grid_torus"])
def test_structural_identities_round_off(mesh):
    if mesh == "sphere":
        V, F = P.icosphere(3)
    elif mesh == "torus":
        V, F = P.torus()
    elif mesh == "genus3":
        V, F = P.genus_surface(3)
    else:  # a flat-grid torus embedded with right triangles in each quad
        V, F = P.torus(n_major=16, n_minor=16, R=2.0, r=0.5)
    sc, G, M, C, JG = operators(V, F)
    D = G.T @ M
    # C G_V = 0 and D JG_E = 0, relative to |C||G| and |D||JG|
    assert abs(C @ G).max() / (abs(C).max() * abs(G).max()) < 1e-12
    assert abs(D @ JG).max() / (abs(D).max() * abs(JG).max()) < 1e-12
    # M_X^{-1} C^T equals J G_E computed independently (report 1.1, Remark)
    assert rel(JG, ops.rotated_edge_gradient(sc, V, F)) < 1e-12
    # L_V is the cotan Laplacian
    assert rel(G.T @ M @ G, -igl.cotmatrix(V, F)) < 1e-12
    # the rotated gradients are tangent
    n = ops.face_normals(V, F)
    g = np.random.default_rng(0).standard_normal(C.shape[0])
    w = (JG @ g).reshape(-1, 3)
    assert np.abs(np.einsum("ij,ij->i", w, n)).max() < 1e-12 * np.abs(w).max()


def test_decomposer_operators_match_and_ranks():
    V, F = P.torus(n_major=10, n_minor=6)
    dec_ = Decomposer(V, F)
    _, G, _M, C, JG = operators(V, F)
    assert rel(dec_.G_V, G) == 0 and rel(dec_.C, C) == 0 and rel(dec_.JG_E, JG) < 1e-15
    # report 1.3: rank G_V = |V| - 1, rank JG_E = |E| - 1, 2|F| = (|V|-1) + (|E|-1) + 2g
    nV, nE, nF = dec_.complex.counts
    rG = np.linalg.matrix_rank(dec_.G_V.toarray())
    rJ = np.linalg.matrix_rank(dec_.JG_E.toarray())
    assert (rG, rJ) == (nV - 1, nE - 1)
    assert 2 * nF == rG + rJ + 2 * 1


def test_local_potential_field_is_curl_free_and_integrates_omega():
    V, F = P.torus(n_major=10, n_minor=6)
    sc, G, _M, C, _JG = operators(V, F)
    f = np.random.default_rng(3).standard_normal(len(V))
    omega = sc.d(0) @ f
    u = ops.local_potential_field(sc, V, F, omega)
    np.testing.assert_allclose(u.reshape(-1), G @ f, atol=1e-12 * np.abs(G @ f).max())
    assert abs(C @ u.reshape(-1)).max() < 1e-12 * np.abs(u).max()


@pytest.mark.parametrize("weights", ["area", "random"])
def test_assemble_equals_the_products_of_its_definitions(weights):
    """hodge.operators.assemble builds JG_E, D, L_V, L_E without the diagonal products; they
    must be the products M^-1 C^T, G^T M, G^T M G, C M^-1 C^T (any positive face weights),
    and the curl the COO construction C[e, 3t + c] = B[e, t] (p_b - p_a)_c."""
    V, F = P.genus_surface(2)
    sc = SimplicialComplex(F, points=V)
    w = ops.face_areas(V, F)
    if weights == "random":
        w = w * np.random.default_rng(3).uniform(0.5, 2.0, len(w))
    M = sp.diags(np.repeat(w, 3))
    o = ops.assemble(sc, V, F, w)
    G = ops.gradient(V, F, len(V))
    B = sp.coo_matrix(sc.boundary(2, oriented=True))
    E = sc.simplices(1)
    ev = V[E[:, 1]] - V[E[:, 0]]
    C = sp.csr_matrix(((B.data[:, None] * ev[B.row]).ravel(),
                       (np.repeat(B.row, 3), (3 * B.col[:, None] + np.arange(3)).ravel())),
                      shape=(len(E), 3 * len(F)))
    assert rel(o["G_V"], G) == 0 and rel(o["C"], C) == 0
    assert rel(o["JG_E"], sp.diags(1.0 / np.repeat(w, 3)) @ C.T) < 1e-15
    assert rel(o["D"], G.T @ M) < 1e-15
    assert rel(o["L_V"], G.T @ M @ G) < 1e-14
    assert rel(o["L_E"], C @ sp.diags(1.0 / np.repeat(w, 3)) @ C.T) < 1e-14
    for A in o.values():
        assert sp.isspmatrix_csr(A)
