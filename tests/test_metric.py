"""Tests of dec.metric: volumes, centres, dual volumes and Hodge stars.

Tolerances: values derived from exactly representable coordinates are compared with
``rtol=1e-14`` (a handful of rounding steps); identities that sum many terms over a mesh are
compared with ``1e-12`` relative to the largest magnitude involved (measured errors are
~1e-15, so this leaves a margin of ~1000 while still failing on any formula error, which
shows up at the 1e-2 level). Comparisons of sparse matrices are made relative to the largest
entry, because entries that are exactly zero in exact arithmetic (right angles) come out as
rounding noise of size ~1e-17 times the scale.
"""

from __future__ import annotations

import itertools
import math

import igl
import numpy as np
import pytest
import scipy.sparse as sp
from scipy.spatial import Delaunay
from small_meshes import icosahedron, kuhn, octahedron, right_triangle, sphere_hull, torus

from dec import SimplicialComplex
from dec.metric import (
    barycenters,
    circumcenters,
    dual_volumes,
    non_positive_star_entries,
    star,
    star_inverse,
    volumes,
)

KINDS = ("barycentric", "circumcentric", "galerkin")
DIAGONAL = ("barycentric", "circumcentric")


# ----------------------------------------------------------------------------- meshes
def equilateral_triangle():
    return np.array([[0.0, 0, 0], [1, 0, 0], [0.5, math.sqrt(3) / 2, 0]]), np.array([[0, 1, 2]])


def corner_tet():
    return np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]), np.array([[0, 1, 2, 3]])


def regular_tet():
    return (np.array([[1.0, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]),
            np.array([[0, 1, 2, 3]]))


def planar_jittered(g=5, jitter=0.35, seed=2):
    """A square grid in R^2 with jittered vertices and a fixed diagonal: not Delaunay, so some
    circumcentric edge stars are negative."""
    x, y = np.meshgrid(np.arange(g + 1.0), np.arange(g + 1.0), indexing="ij")
    V = np.stack([x.ravel(), y.ravel()], axis=1)
    V += np.random.default_rng(seed).uniform(-jitter, jitter, size=V.shape)
    i, j = np.meshgrid(np.arange(g), np.arange(g), indexing="ij")
    i, j = i.ravel(), j.ravel()

    def idx(a, b):
        return a * (g + 1) + b

    a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
    return V, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def planar_delaunay(g=5, jitter=0.3, seed=3):
    """Delaunay triangulation (scipy) of a grid in R^2 with jittered interior vertices."""
    x, y = np.meshgrid(np.arange(g + 1.0), np.arange(g + 1.0), indexing="ij")
    P = np.stack([x.ravel(), y.ravel()], axis=1)
    inner = np.all((P > 0) & (P < g), axis=1)
    P[inner] += np.random.default_rng(seed).uniform(-jitter, jitter, size=(inner.sum(), 2))
    return P, Delaunay(P).simplices.astype(np.int64)


TRIANGLE_MESHES = {
    "octahedron": octahedron, "icosahedron": icosahedron, "sphere_hull": sphere_hull,
    "torus": torus, "planar_jittered": planar_jittered, "planar_delaunay": planar_delaunay,
}
TET_MESHES = {"kuhn": kuhn, "kuhn_jittered": lambda: kuhn(2, 0.25)}
ALL_MESHES = {**TRIANGLE_MESHES, **TET_MESHES, "corner_tet": corner_tet,
              "right_triangle": right_triangle}


def make(builder):
    V, T = builder()
    return SimplicialComplex(T, points=V), V, T


def rel_diff(A, B) -> float:
    """max |A - B| / max |B| for dense or sparse matrices / arrays."""
    A = A.toarray() if sp.issparse(A) else np.asarray(A)
    B = B.toarray() if sp.issparse(B) else np.asarray(B)
    return float(np.abs(A - B).max() / np.abs(B).max())


# ----------------------------------------------------------------------------- exact values
def test_right_triangle_circumcentric_exact():
    sc, _, _ = make(right_triangle)
    assert sc.simplices(1).tolist() == [[0, 1], [0, 2], [1, 2]]
    # the circumcentre (1/2, 1/2) is computed exactly, so every value is exact up to a few ulps
    np.testing.assert_allclose(star(sc, 0, "circumcentric").diagonal(), [1 / 4, 1 / 8, 1 / 8],
                               rtol=1e-14)
    np.testing.assert_allclose(star(sc, 1, "circumcentric").diagonal(), [0.5, 0.5, 0.0],
                               rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(star(sc, 2, "circumcentric").toarray(), [[2.0]], rtol=1e-14)


def test_right_triangle_barycentric_exact():
    sc, _, _ = make(right_triangle)
    np.testing.assert_allclose(star(sc, 0).diagonal(), [1 / 6] * 3, rtol=1e-14)
    # dual of an edge in one triangle: segment from the edge midpoint to the barycentre
    np.testing.assert_allclose(star(sc, 1).diagonal(),
                               [math.sqrt(5) / 6, math.sqrt(5) / 6, 1 / 6], rtol=1e-14)
    np.testing.assert_allclose(star(sc, 2).toarray(), [[2.0]], rtol=1e-14)


def test_equilateral_triangle_circumcentric():
    sc, _, _ = make(equilateral_triangle)
    # dual edge = inradius 1/(2 sqrt 3); dual vertex area = area / 3
    np.testing.assert_allclose(star(sc, 1, "circumcentric").diagonal(),
                               [1 / (2 * math.sqrt(3))] * 3, rtol=1e-14)
    np.testing.assert_allclose(star(sc, 0, "circumcentric").diagonal(),
                               [math.sqrt(3) / 12] * 3, rtol=1e-14)
    assert non_positive_star_entries(sc) == {0: 0, 1: 0, 2: 0}


def test_right_triangle_non_positive_count():
    sc, _, _ = make(right_triangle)
    assert non_positive_star_entries(sc) == {0: 0, 1: 1, 2: 0}
    assert non_positive_star_entries(sc, "barycentric") == {0: 0, 1: 0, 2: 0}


def test_corner_tet_exact():
    sc, _, _ = make(corner_tet)
    for kind in DIAGONAL:
        np.testing.assert_allclose(dual_volumes(sc, 0, kind).sum(), 1 / 6, rtol=1e-14)
        np.testing.assert_allclose(star(sc, 0, kind).diagonal().sum(), 1 / 6, rtol=1e-14)
    for kind in KINDS:
        np.testing.assert_allclose(star(sc, 3, kind).toarray(), [[6.0]], rtol=1e-14)
    np.testing.assert_allclose(star(sc, 0, "barycentric").diagonal(), [1 / 24] * 4, rtol=1e-14)
    # circumcentre (1/2, 1/2, 1/2) is outside the tet: the vertex cell of 0 is the cube
    # [0, 1/2]^3 and the signed cells of the far edges and face are negative
    np.testing.assert_allclose(star(sc, 0, "circumcentric").diagonal(),
                               [1 / 8, 1 / 72, 1 / 72, 1 / 72], rtol=1e-13)
    np.testing.assert_allclose(star(sc, 1, "circumcentric").diagonal(),
                               [1 / 4] * 3 + [-1 / 24] * 3, rtol=1e-13)
    np.testing.assert_allclose(star(sc, 2, "circumcentric").diagonal(), [1, 1, 1, -1 / 3],
                               rtol=1e-13)
    assert non_positive_star_entries(sc) == {0: 0, 1: 3, 2: 1, 3: 0}


def test_volumes_match_igl():
    for builder in TRIANGLE_MESHES.values():
        sc, V, F = make(builder)
        np.testing.assert_allclose(volumes(sc, 2), igl.doublearea(V, F) / 2, rtol=1e-12)
        np.testing.assert_allclose(volumes(sc, 0), 1.0)
        E = sc.simplices(1)
        np.testing.assert_allclose(volumes(sc, 1), np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1),
                                   rtol=1e-14)
    for builder in TET_MESHES.values():
        sc, V, T = make(builder)
        np.testing.assert_allclose(volumes(sc, 3), np.abs(igl.volume(V, T)), rtol=1e-12)
        np.testing.assert_allclose(volumes(sc, 2), igl.doublearea(V, sc.simplices(2)) / 2,
                                   rtol=1e-12)


def test_volumes_gram_formula_in_higher_codimension():
    # a triangle and a tet in R^5 go through the singular-value branch; compare with the Gram
    # determinant sqrt(det G)/k! computed directly
    rng = np.random.default_rng(7)
    V = rng.normal(size=(4, 5))
    sc = SimplicialComplex(np.array([[0, 1, 2, 3]]), points=V)
    for k in (2, 3):
        S = sc.simplices(k)
        E = V[S[:, 1:]] - V[S[:, :1]]
        G = E @ np.swapaxes(E, 1, 2)
        np.testing.assert_allclose(volumes(sc, k), np.sqrt(np.linalg.det(G)) / math.factorial(k),
                                   rtol=1e-12)


def test_circumcenters_and_barycenters():
    for builder in (sphere_hull, kuhn, lambda: kuhn(2, 0.25), planar_delaunay):
        sc, V, _ = make(builder)
        for k in range(sc.dim + 1):
            S = sc.simplices(k)
            c = circumcenters(sc, k)
            dist = np.linalg.norm(V[S] - c[:, None, :], axis=2)
            np.testing.assert_allclose(dist, dist[:, :1].repeat(k + 1, axis=1), rtol=1e-12)
            # the circumcentre lies in the affine hull: c - p0 equals its projection on span(E)
            if k:
                E = V[S[:, 1:]] - V[S[:, :1]]                      # (m, k, d)
                r = c - V[S[:, 0]]
                coef = np.linalg.solve(E @ np.swapaxes(E, 1, 2), (E @ r[..., None]))
                proj = (np.swapaxes(E, 1, 2) @ coef)[..., 0]
                np.testing.assert_allclose(proj, r, atol=1e-12 * np.abs(V).max())
            np.testing.assert_allclose(barycenters(sc, k), V[S].mean(axis=1), rtol=1e-14)


# ----------------------------------------------------------------------------- identities
@pytest.mark.parametrize("name", sorted(ALL_MESHES))
@pytest.mark.parametrize("kind", DIAGONAL)
def test_vertex_dual_volumes_sum_to_total_volume(name, kind):
    sc, _, _ = make(ALL_MESHES[name])
    total = volumes(sc, sc.dim).sum()
    np.testing.assert_allclose(dual_volumes(sc, 0, kind).sum(), total, rtol=1e-12)
    np.testing.assert_allclose(star(sc, 0, kind).diagonal().sum(), total, rtol=1e-12)


@pytest.mark.parametrize("name", sorted(ALL_MESHES))
def test_circumcentric_primal_dual_volume_identity(name):
    # the joins of sigma and its (signed) circumcentric dual cell tile the complex C(n,k)
    # times: sum_sigma |sigma| |*sigma| = C(n,k) |M|, for every k, well-centred or not
    sc, _, _ = make(ALL_MESHES[name])
    n = sc.dim
    total = volumes(sc, n).sum()
    for k in range(n + 1):
        s = (volumes(sc, k) * dual_volumes(sc, k, "circumcentric")).sum()
        np.testing.assert_allclose(s, math.comb(n, k) * total, rtol=1e-12)


@pytest.mark.parametrize("name", sorted(TRIANGLE_MESHES))
def test_circumcentric_star_gives_cotangent_laplacian_on_triangles(name):
    sc, V, F = make(TRIANGLE_MESHES[name])
    d0 = sc.d(0)
    assert rel_diff(d0.T @ star(sc, 1, "circumcentric") @ d0, -igl.cotmatrix(V, F)) < 1e-12


def test_jittered_planar_mesh_is_not_well_centred():
    # makes the cotangent test above cover negative circumcentric edge stars
    sc, _, _ = make(planar_jittered)
    assert non_positive_star_entries(sc)[1] > 0
    assert (star(sc, 1, "circumcentric").diagonal() < 0).any()


def test_circumcentric_laplacian_on_tets_differs_from_cotangent_except_regular():
    # For tetrahedra d0^T *1 d0 (circumcentric) is not the P1 stiffness in general: applied to
    # a linear function, the DEC row of a tet sums the circumcentric vertex areas of its faces,
    # the FEM row a third of each face area. Equilateral faces (regular tet): equal.
    sc, V, T = make(regular_tet)
    d0 = sc.d(0)
    assert rel_diff(d0.T @ star(sc, 1, "circumcentric") @ d0, -igl.cotmatrix(V, T)) < 1e-12
    # corner tet: circumcentric weight of edge (0, 1) is 1/4, the cotangent weight is 1/6
    sc, V, T = make(corner_tet)
    d0 = sc.d(0)
    L = (d0.T @ star(sc, 1, "circumcentric") @ d0).toarray()
    np.testing.assert_allclose(L[0, 1], -1 / 4, rtol=1e-13)
    np.testing.assert_allclose(-igl.cotmatrix(V, T).toarray()[0, 1], -1 / 6, rtol=1e-13)


@pytest.mark.parametrize("name", ["kuhn", "kuhn_jittered"])
def test_circumcentric_tet_laplacian_has_linear_precision(name):
    # the signed circumcentric vertex cells close up, so L0 annihilates linear functions at
    # interior vertices (the 3D property that does hold)
    sc, V, _ = make(TET_MESHES[name])
    d0 = sc.d(0)
    L = d0.T @ star(sc, 1, "circumcentric") @ d0
    inner = np.all((V > 1e-9) & (V < 1 - 1e-9), axis=1)
    assert inner.any()
    for axis in range(3):
        r = L @ V[:, axis]
        assert np.abs(r[inner]).max() <= 1e-12 * abs(L).max()
    # the check can fail: the barycentric star has no linear precision on a jittered mesh
    Lb = d0.T @ star(sc, 1, "barycentric") @ d0
    if name == "kuhn_jittered":
        assert np.abs((Lb @ V[:, 0])[inner]).max() > 1e-6 * abs(Lb).max()


@pytest.mark.parametrize("name", sorted({**TRIANGLE_MESHES, **TET_MESHES,
                                         "corner_tet": corner_tet}))
def test_whitney_stiffness_is_cotangent_laplacian(name):
    # d of a Whitney 0-form is a Whitney 1-form: d0^T M1 d0 is the P1 stiffness matrix
    sc, V, T = make({**ALL_MESHES, "corner_tet": corner_tet}[name])
    d0 = sc.d(0)
    assert rel_diff(d0.T @ star(sc, 1, "galerkin") @ d0, -igl.cotmatrix(V, T)) < 1e-12


@pytest.mark.parametrize("name", sorted({**TRIANGLE_MESHES, **TET_MESHES}))
def test_whitney_mass_0_is_p1_mass(name):
    sc, V, T = make({**TRIANGLE_MESHES, **TET_MESHES}[name])
    M = star(sc, 0, "galerkin")
    assert rel_diff(M, igl.massmatrix(V, T, igl.MASSMATRIX_TYPE_FULL)) < 1e-12


@pytest.mark.parametrize("name", sorted(ALL_MESHES))
def test_whitney_mass_is_symmetric_positive_definite(name):
    sc, _, _ = make(ALL_MESHES[name])
    n = sc.dim
    vol = volumes(sc, n)
    for k in range(n + 1):
        M = star(sc, k, "galerkin")
        assert isinstance(M, sp.csr_matrix) and M.shape == (sc.counts[k],) * 2
        assert (M != M.T).nnz == 0                      # assembled symmetric exactly
        ev = np.linalg.eigvalsh(M.toarray())
        # Whitney forms are linearly independent; measured min/max eigenvalue ratio >= 0.02
        assert ev[0] > 1e-3 * ev[-1]
    np.testing.assert_allclose(star(sc, n, "galerkin").toarray(), np.diag(1 / vol), rtol=1e-12)


def _whitney_by_quadrature(P: np.ndarray, k: int) -> np.ndarray:
    """Local Whitney mass matrix of one triangle/tet in R^3 by an exact degree-2 rule, with
    gradients from the pseudo-inverse of the edge matrix and forms as vectors (cross
    products for 2-forms)."""
    n = len(P) - 1
    E = (P[1:] - P[0]).T                                 # (3, n)
    g = np.linalg.pinv(E)                                # rows: grad lambda_1..n
    grad = np.vstack([-g.sum(axis=0), g])
    vol = np.sqrt(np.linalg.det(E.T @ E)) / math.factorial(n)
    if n == 2:
        pts = [np.array(c) for c in ([0.5, 0.5, 0], [0, 0.5, 0.5], [0.5, 0, 0.5])]
    else:
        a, b = (5 + 3 * math.sqrt(5)) / 20, (5 - math.sqrt(5)) / 20
        pts = [np.full(4, b) + (a - b) * np.eye(4)[i] for i in range(4)]
    faces = list(itertools.combinations(range(n + 1), k + 1))

    def whitney(face, lam):
        if k == 0:
            return np.array([lam[face[0]]])
        if k == 1:
            i, j = face
            return lam[i] * grad[j] - lam[j] * grad[i]
        if k == 2:
            i, j, l = face
            return 2 * (lam[i] * np.cross(grad[j], grad[l]) - lam[j] * np.cross(grad[i], grad[l])
                        + lam[l] * np.cross(grad[i], grad[j]))
        raise AssertionError

    M = np.zeros((len(faces), len(faces)))
    for lam in pts:
        W = [whitney(f, lam) for f in faces]
        M += np.array([[w1 @ w2 for w2 in W] for w1 in W]) * vol / len(pts)
    return M


@pytest.mark.parametrize("k", [0, 1, 2])
def test_whitney_mass_matches_quadrature(k):
    rng = np.random.default_rng(11)
    for n in (2, 3):
        if k >= n:
            continue
        P = rng.normal(size=(n + 1, 3))
        sc = SimplicialComplex(np.arange(n + 1)[None, :], points=P)
        M = star(sc, k, "galerkin").toarray()
        # local face order = sorted combinations = sc.simplices(k) order for one simplex
        assert rel_diff(M, _whitney_by_quadrature(P, k)) < 1e-12


# ----------------------------------------------------------------------------- invariances
@pytest.mark.parametrize("name", ["torus", "kuhn_jittered", "planar_jittered", "corner_tet"])
def test_orientation_flip_gives_identical_stars(name):
    sc, V, T = make(ALL_MESHES[name])
    T2 = T.copy()
    flip = np.arange(len(T)) % 2 == 0
    T2[flip, 0], T2[flip, 1] = T[flip, 1], T[flip, 0]
    sc2 = SimplicialComplex(T2, points=V)
    assert (sc2.orientation[flip] == -sc.orientation[flip]).all()
    for kind in KINDS:
        for k in range(sc.dim + 1):
            # same sorted simplices, same arithmetic: identical to the last bit
            assert (star(sc, k, kind) != star(sc2, k, kind)).nnz == 0


@pytest.mark.parametrize("name", ["icosahedron", "torus", "kuhn", "kuhn_jittered"])
def test_rigid_motion_invariance(name):
    sc, V, T = make(ALL_MESHES[name])
    Q, _ = np.linalg.qr(np.random.default_rng(5).normal(size=(3, 3)))
    sc2 = SimplicialComplex(T, points=V @ Q.T + np.array([1.5, -2.0, 0.5]))
    for kind in KINDS:
        for k in range(sc.dim + 1):
            # rounding of the rotated coordinates perturbs entries by ~1e-15 relative
            assert rel_diff(star(sc2, k, kind), star(sc, k, kind)) < 1e-12


@pytest.mark.parametrize("name", ["sphere_hull", "planar_jittered", "kuhn_jittered"])
def test_scaling(name):
    sc, V, T = make(ALL_MESHES[name])
    s = 3.7
    sc2 = SimplicialComplex(T, points=s * V)
    n = sc.dim
    for kind in KINDS:
        for k in range(n + 1):
            assert rel_diff(star(sc2, k, kind), s ** (n - 2 * k) * star(sc, k, kind)) < 1e-12


def test_star_inverse():
    sc, _, _ = make(sphere_hull)
    for kind in DIAGONAL:
        for k in range(3):
            P = (star(sc, k, kind) @ star_inverse(sc, k, kind)).toarray()
            np.testing.assert_allclose(P, np.eye(sc.counts[k]), rtol=1e-14, atol=1e-14)


# ----------------------------------------------------------------------------- errors
def test_needs_points():
    sc = SimplicialComplex(np.array([[0, 1, 2]]))
    for f in (lambda: volumes(sc, 0), lambda: star(sc, 1), lambda: dual_volumes(sc, 0),
              lambda: circumcenters(sc, 1), lambda: non_positive_star_entries(sc)):
        with pytest.raises(ValueError, match=r"needs vertex coordinates: "
                                             r"SimplicialComplex\(simplices, points=V\)"):
            f()


def test_degenerate_triangle_is_named():
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 2, 0]])   # 1, 2, 3 collinear
    sc = SimplicialComplex(np.array([[0, 1, 2], [1, 3, 2]]), points=V)
    with pytest.raises(ValueError, match=r"top simplex row 1 with vertices \[1, 2, 3\] is "
                                         r"degenerate"):
        star(sc, 0)


def test_thin_but_valid_triangle_is_accepted():
    # height 1e-9: area / mean edge^2 ~ 7e-10, far above the 1e-14 criterion
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0.5, 1e-9, 0]])
    sc = SimplicialComplex(np.array([[0, 1, 2]]), points=V)
    np.testing.assert_allclose(volumes(sc, 2), [0.5e-9], rtol=1e-6)
    assert star(sc, 0, "barycentric").diagonal().min() > 0


def test_non_pure_and_dimension_errors():
    V = np.zeros((5, 3))
    V[:3] = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    V[3:] = [[2, 2, 0], [3, 2, 0]]
    sc = SimplicialComplex([np.array([[0, 1, 2]]), np.array([[3, 4]])], points=V)
    with pytest.raises(ValueError, match="not pure"):
        star(sc, 0)
    sc = SimplicialComplex(np.array([[0, 1, 2]]), points=np.array([[0.0], [1.0], [2.0]]))
    with pytest.raises(ValueError, match=r"dimension 2 .* R\^1"):
        volumes(sc, 1)
    sc, _, _ = make(right_triangle)
    with pytest.raises(ValueError, match=r"degree k must be an integer in \[0, 2\]"):
        star(sc, 3)


def test_unknown_kind():
    sc, _, _ = make(right_triangle)
    for f in (star, star_inverse):
        with pytest.raises(ValueError, match="'barycentric', 'circumcentric', 'galerkin'"):
            f(sc, 0, "voronoi")
    with pytest.raises(ValueError, match=r"valid kinds: 'barycentric', 'circumcentric'$"):
        dual_volumes(sc, 0, "galerkin")
    with pytest.raises(ValueError, match="valid kinds"):
        non_positive_star_entries(sc, "dual")


def test_star_inverse_zero_entry_names_hypotenuse():
    sc, _, _ = make(right_triangle)
    with pytest.raises(ValueError, match=r"1-simplex 2 \[1, 2\] has a dual cell of volume"):
        star_inverse(sc, 1, "circumcentric")
    # barycentric is fine on the same mesh
    assert star_inverse(sc, 1, "barycentric").diagonal().min() > 0


def test_star_inverse_zero_entry_from_rounding():
    # a right angle at a rotated, non-representable position: the zero comes out as rounding
    # noise and is still recognised
    V, F = right_triangle()
    Q, _ = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))
    sc = SimplicialComplex(F, points=0.3 * V @ Q.T + 0.1)
    assert non_positive_star_entries(sc) == {0: 0, 1: 1, 2: 0}
    with pytest.raises(ValueError, match=r"\[1, 2\]"):
        star_inverse(sc, 1, "circumcentric")


def test_galerkin_inverse_and_count_refused():
    sc, _, _ = make(right_triangle)
    with pytest.raises(ValueError, match=r"dense.*spd_factor"):
        star_inverse(sc, 1, "galerkin")
    with pytest.raises(ValueError, match="not diagonal"):
        non_positive_star_entries(sc, "galerkin")
