"""Marching tetrahedra: level-set mesh, orientation, B_V, B_F, degenerate values, validation."""

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from dec import SimplicialComplex
from dec.primitives import kuhn_grid
from meshing.marching import LevelSetMesh, marching_tets

BOX = ((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))


def sphere_sdf(X, r=0.61, c=(0.013, -0.007, 0.011)):
    return np.linalg.norm(X - np.asarray(c), axis=1) - r


def torus_sdf(X, R=0.6, r=0.27):
    return np.sqrt((np.hypot(X[:, 0], X[:, 1]) - R) ** 2 + X[:, 2] ** 2) - r


@pytest.fixture(scope="module")
def sphere():
    V, T = kuhn_grid((10, 10, 10), *BOX)
    phi = sphere_sdf(V)
    return V, T, phi, marching_tets(V, T, phi)


@pytest.fixture(scope="module")
def torus():
    V, T = kuhn_grid((16, 16, 12), (-1, -1, -0.5), (1, 1, 0.5))
    phi = torus_sdf(V)
    return V, T, phi, marching_tets(V, T, phi)


@pytest.fixture(scope="module")
def plane():
    """A linear function cutting the box: the level set reaches the boundary of the tets."""
    V, T = kuhn_grid((5, 4, 3), (0, 0, 0), (1.0, 0.8, 0.6))
    a = np.array([0.7, -0.4, 0.55])
    phi = V @ a - 0.123
    return V, T, phi, marching_tets(V, T, phi)


CASES = ["sphere", "torus", "plane"]


@pytest.fixture(params=CASES)
def case(request):
    return request.getfixturevalue(request.param)


def tet_gradients(V, T, f):
    """Gradient of the P1 interpolant of f in each tet (independent 3x3 solves)."""
    X = V[T]
    A = X[:, 1:] - X[:, :1]
    df = f[T[:, 1:]] - f[T[:, :1]]
    return np.linalg.solve(A, df[:, :, None])[:, :, 0]


def face_normals(V0, F0):
    return np.cross(V0[F0[:, 1]] - V0[F0[:, 0]], V0[F0[:, 2]] - V0[F0[:, 0]])


# ---------------------------------------------------------------- B_V and the vertices


def test_B_V_interpolates_linear_functions_exactly(case):
    V, _T, _phi, ls = case
    rng = np.random.default_rng(3)
    for _ in range(3):
        a, b = rng.standard_normal(3), rng.standard_normal()
        f = V @ a + b
        got, want = ls.B_V @ f, ls.V0 @ a + b
        assert np.abs(got - want).max() <= 1e-13 * np.abs(f).max()
    np.testing.assert_allclose(ls.B_V @ V, ls.V0, rtol=0, atol=1e-15)


def test_vertices_lie_on_the_level(case):
    V, T, phi, ls = case
    scale = np.abs(phi).max()
    assert np.abs(ls.B_V @ phi - ls.level).max() <= 1e-13 * scale
    ls2 = marching_tets(V, T, phi + 2.5, level=2.5)
    assert np.abs(ls2.B_V @ (phi + 2.5) - 2.5).max() <= 1e-13 * (scale + 2.5)
    assert len(ls2.V0) == len(ls.V0)


def test_B_V_structure(case):
    V, T, phi, ls = case
    B = ls.B_V
    n0 = len(ls.V0)
    assert sp.isspmatrix_csr(B) and B.shape == (n0, len(V))
    assert np.array_equal(np.diff(B.indptr), np.full(n0, 2))
    assert (B.data > 0).all() and (B.data < 1).all()      # generic values: no crossing at a vertex
    np.testing.assert_allclose(np.asarray(B.sum(axis=1)).ravel(), 1.0, atol=1e-15)
    cols = B.indices.reshape(-1, 2)
    assert np.array_equal(cols, ls.vertex_edge)
    assert (ls.vertex_edge[:, 0] < ls.vertex_edge[:, 1]).all()
    np.testing.assert_array_equal(B.data.reshape(-1, 2)[:, 1], ls.vertex_t)
    # one vertex per crossing edge, every crossing edge present, ordered lexicographically
    pos = phi >= 0
    sc = SimplicialComplex(T)
    E = sc.simplices(1)
    crossing = E[pos[E[:, 0]] != pos[E[:, 1]]]
    assert np.array_equal(crossing, ls.vertex_edge)


def test_result_is_frozen_and_read_only(sphere):
    ls = sphere[3]
    assert isinstance(ls, LevelSetMesh)
    with pytest.raises(dataclasses.FrozenInstanceError):
        ls.V0 = np.zeros((1, 3))
    for name in ("V0", "F0", "vertex_edge", "vertex_t", "face_tet", "edges0", "edge_kind",
                 "edge_triangle", "edge_tet"):
        arr = getattr(ls, name)
        assert not arr.flags.writeable, name
        with pytest.raises(ValueError):
            arr[0] = 0
    with pytest.raises(ValueError):
        ls.B_V.data[0] = 2.0
    assert ls.V0.dtype == np.float64 and ls.F0.dtype == np.int64
    assert ls.n_vertices == len(ls.V0) and ls.n_faces == len(ls.F0)
    assert "LevelSetMesh" in repr(ls)


# ---------------------------------------------------------------- topology and orientation


@pytest.mark.parametrize("name, betti", [("sphere", [1, 0, 1]), ("torus", [1, 2, 1])])
def test_closed_surfaces(request, name, betti):
    _V, _T, _phi, ls = request.getfixturevalue(name)
    sc = ls.complex()
    assert sc.points is not None and np.array_equal(sc.points, ls.V0)
    assert sc.is_closed and sc.is_manifold and sc.is_orientable
    assert sc.is_consistently_oriented()
    assert sc.betti_numbers() == betti
    assert sc.euler_characteristic() == 2 - betti[1]


def test_plane_gives_a_disc(plane):
    sc = plane[3].complex()
    assert sc.is_manifold and not sc.is_closed and sc.is_consistently_oriented()
    assert sc.betti_numbers() == [1, 0, 0] and sc.n_boundary_components() == 1


def test_normals_point_along_increasing_values(case):
    V, T, phi, ls = case
    g = tet_gradients(V, T, phi)[ls.face_tet]
    n = face_normals(ls.V0, ls.F0)
    assert (np.einsum("ij,ij->i", n, g) > 0).all()


def test_outward_for_an_sdf(sphere, torus):
    for _V, _T, _phi, ls in (sphere, torus):
        n = face_normals(ls.V0, ls.F0)
        vol = np.einsum("ij,ij->i", ls.V0[ls.F0[:, 0]], n).sum() / 6
        assert vol > 0


def test_orientation_does_not_depend_on_tet_orientation_or_order(torus):
    V, T, phi, ls = torus
    rng = np.random.default_rng(5)
    T2 = T.copy()
    flip = rng.random(len(T)) < 0.5
    T2[flip] = T2[flip][:, [1, 0, 2, 3]]                     # negative signed volume
    perm = rng.permutation(len(T))
    T2 = T2[perm]
    ls2 = marching_tets(V, T2, phi)
    assert len(ls2.F0) == len(ls.F0) and np.array_equal(ls2.vertex_edge, ls.vertex_edge)
    g = tet_gradients(V, T2, phi)[ls2.face_tet]
    assert (np.einsum("ij,ij->i", face_normals(ls2.V0, ls2.F0), g) > 0).all()
    sc = ls2.complex()
    assert sc.is_consistently_oriented() and sc.betti_numbers() == [1, 2, 1]


def test_face_tet_contains_the_triangle(case):
    _V, T, _phi, ls = case
    assert (np.diff(ls.face_tet) >= 0).all()
    labels = ls.vertex_edge[ls.F0].reshape(len(ls.F0), -1)          # (m0, 6)
    tets = T[ls.face_tet]
    assert (labels[:, :, None] == tets[:, None, :]).any(axis=2).all()
    # the crossing edges of a triangle are distinct edges of that tet
    assert (np.diff(np.sort(ls.F0, axis=1), axis=1) > 0).all()


def test_triangle_counts_per_sign_pattern(case):
    _V, T, phi, ls = case
    npos = (phi[T] >= 0).sum(axis=1)
    expected = np.where(npos == 2, 2, np.where((npos == 1) | (npos == 3), 1, 0))
    assert np.array_equal(np.bincount(ls.face_tet, minlength=len(T)), expected)


def test_quads_split_along_the_shorter_diagonal(case):
    _V, _T, _phi, ls = case
    k4 = np.nonzero(ls.edge_kind == 4)[0]
    assert k4.size
    _tets, inv, counts = np.unique(ls.face_tet, return_inverse=True, return_counts=True)
    quad_faces = np.nonzero(counts[inv] == 2)[0].reshape(-1, 2)     # consecutive pairs
    four = np.sort(ls.F0[quad_faces].reshape(-1, 6), axis=1)
    four = np.stack([np.unique(r) for r in four])                  # (q, 4) vertices
    qt = ls.face_tet[quad_faces[:, 0]]
    row = {t: i for i, t in enumerate(qt.tolist())}
    for e in k4:
        u, w = ls.edges0[e]
        other = [x for x in four[row[int(ls.edge_tet[e])]] if x not in (u, w)]
        assert len(other) == 2
        d_used = np.linalg.norm(ls.V0[u] - ls.V0[w])
        d_other = np.linalg.norm(ls.V0[other[0]] - ls.V0[other[1]])
        assert d_used <= d_other
    assert len(k4) == len(qt)


# ---------------------------------------------------------------- edges and B_F


def test_edges0_order_and_kinds(case):
    _V, T, _phi, ls = case
    assert np.array_equal(ls.edges0, SimplicialComplex(ls.F0).simplices(1))
    kinds = set(np.unique(ls.edge_kind).tolist())
    assert kinds == {3, 4}
    k3, k4 = ls.edge_kind == 3, ls.edge_kind == 4
    assert (ls.edge_triangle[k4] == -1).all() and (ls.edge_tet[k3] == -1).all()
    assert (ls.edge_tet[k4] >= 0).all() and (np.diff(ls.edge_triangle[k3], axis=1) > 0).all()
    amb = SimplicialComplex(T)
    assert (amb.index(2, ls.edge_triangle[k3], missing="mask") >= 0).all()
    # kind 4: both crossing edges in the claimed tet, and they share no vertex
    lab = np.concatenate([ls.vertex_edge[ls.edges0[k4, 0]], ls.vertex_edge[ls.edges0[k4, 1]]],
                         axis=1)
    assert np.array_equal(np.sort(lab, axis=1), np.sort(T[ls.edge_tet[k4]], axis=1))


def test_B_F_rows_sum_to_one_and_reproduce_continuous_fields(case):
    V, T, phi, ls = case
    B = ls.B_F
    assert sp.isspmatrix_csr(B) and B.shape == (len(ls.edges0), 4 * len(T))
    np.testing.assert_allclose(np.asarray(B.sum(axis=1)).ravel(), 1.0, atol=1e-14)
    assert (B.data > 0).all() and (B.data <= 1).all()
    rng = np.random.default_rng(11)
    for f in (rng.standard_normal(len(V)), V @ rng.standard_normal(3), phi):
        gC = f[T].ravel()                                        # corner 4t+i = f[T[t, i]]
        mid = 0.5 * (ls.B_V @ f)[ls.edges0].sum(axis=1)
        assert np.abs(B @ gC - mid).max() <= 1e-14 * np.abs(f).max()
    # the midpoint itself (a vector-valued continuous field)
    mid = 0.5 * ls.V0[ls.edges0].sum(axis=1)
    np.testing.assert_allclose(B @ V[T].reshape(-1, 3), mid, rtol=0, atol=1e-15)


def test_B_F_weights_are_barycentric_in_the_claimed_simplex(case):
    V, T, _phi, ls = case
    coo = ls.B_F.tocoo()
    r, c, w = coo.row, coo.col, coo.data
    tet, loc = c // 4, c % 4
    lab = T[tet, loc]
    kind = ls.edge_kind[r]
    # kind 4: 4 corners of edge_tet; kind 3: corners of the triangle's labels only
    k4 = kind == 4
    assert (tet[k4] == ls.edge_tet[r[k4]]).all()
    assert np.array_equal(np.bincount(r[k4], minlength=len(ls.edges0))[ls.edge_kind == 4],
                          np.full((ls.edge_kind == 4).sum(), 4))
    assert (ls.edge_triangle[r[~k4]] == lab[~k4, None]).any(axis=1).all()
    # per (edge, tet): weights sum to 1 / number of tets, each in [0, 1] once multiplied
    key = r * len(T) + tet
    ukey, inv = np.unique(key, return_inverse=True)
    ue = ukey // len(T)
    ntet = np.bincount(ue, minlength=len(ls.edges0))
    per = np.bincount(inv, weights=w)
    np.testing.assert_allclose(per * ntet[ue], 1.0, atol=1e-14)
    bary = w * ntet[r]
    assert (bary >= 0).all() and (bary <= 1 + 1e-15).all()
    # reconstruct the midpoint in every tet separately
    mids = np.zeros((len(ukey), 3))
    np.add.at(mids, inv, bary[:, None] * V[lab])
    want = 0.5 * ls.V0[ls.edges0[ue]].sum(axis=1)
    np.testing.assert_allclose(mids, want, rtol=0, atol=1e-13)
    # kind 3: the number of tets equals the number of ambient tets around the triangle
    amb = SimplicialComplex(T)
    k3e = np.nonzero(ls.edge_kind == 3)[0]
    cof = amb.coface_count(2)[amb.index(2, ls.edge_triangle[k3e])]
    assert np.array_equal(ntet[k3e], cof)
    assert np.array_equal(np.diff(ls.B_F.indptr)[k3e], 3 * cof)


def test_B_F_has_3_corner_rows_on_the_boundary(plane):
    ls = plane[3]
    nnz = np.diff(ls.B_F.indptr)
    k3 = ls.edge_kind == 3
    assert set(nnz[k3].tolist()) == {3, 6} and set(nnz[~k3].tolist()) == {4}


# ---------------------------------------------------------------- cross-check with open3d


@pytest.mark.parametrize("name", CASES)
def test_matches_open3d(request, name):
    from meshing.io import open3d_level_set

    V, T, phi, ls = request.getfixturevalue(name)
    W, F = open3d_level_set(V, T, phi, 0.0)
    assert len(W) == len(ls.V0) and len(F) == len(ls.F0)
    d, j = cKDTree(W).query(ls.V0)
    assert d.max() <= 1e-12 and len(np.unique(j)) == len(W)        # same vertex sets
    area = np.linalg.norm(face_normals(ls.V0, ls.F0), axis=1).sum() / 2
    area3 = np.linalg.norm(face_normals(W, F), axis=1).sum() / 2
    assert abs(area - area3) <= 1e-10 * area
    chi = len(W) - len(SimplicialComplex(F).simplices(1)) + len(F)
    assert chi == ls.complex().euler_characteristic()


# ---------------------------------------------------------------- degenerate values


def test_values_exactly_at_the_level():
    V, T = kuhn_grid((8, 8, 8), *BOX)                 # grid step 0.25: |x| = 0.5 at vertices
    phi = np.linalg.norm(V, axis=1) - 0.5
    n_at = int((phi == 0).sum())
    assert n_at > 0
    ls = marching_tets(V, T, phi)
    assert ls.n_degenerate == n_at
    assert 0.0 <= ls.min_area_ratio < 1e-12                  # zero-area triangles reported
    for arr in (ls.V0, ls.vertex_t, ls.B_V.data, ls.B_F.data):
        assert np.isfinite(arr).all()
    assert ((ls.vertex_t >= 0) & (ls.vertex_t <= 1)).all()
    at_vertex = (ls.vertex_t == 0) | (ls.vertex_t == 1)
    assert at_vertex.any()
    # the >= rule keeps the combinatorics generic: still a closed sphere
    sc = ls.complex()
    assert sc.is_closed and sc.is_manifold and sc.is_consistently_oriented()
    assert sc.betti_numbers() == [1, 0, 1]
    # sign rule: crossing edges have one value < level and the other >= level
    fa, fb = phi[ls.vertex_edge[:, 0]], phi[ls.vertex_edge[:, 1]]
    assert ((fa < 0) != (fb < 0)).all()
    res = np.abs(ls.B_V @ phi)
    assert res.max() <= 1e-15 and (res[at_vertex] == 0).all()
    assert np.array_equal(ls.V0[at_vertex],
                          V[np.where(ls.vertex_t == 0, ls.vertex_edge[:, 0],
                                     ls.vertex_edge[:, 1])[at_vertex]])
    np.testing.assert_allclose(np.asarray(ls.B_F.sum(axis=1)).ravel(), 1.0, atol=1e-14)


def test_level_equal_to_some_values_on_a_plane():
    V, T = kuhn_grid((4, 4, 4))
    phi = V[:, 2] - 0.5                                   # a whole grid layer at the level
    ls = marching_tets(V, T, phi)
    assert ls.n_degenerate == 25 and np.isfinite(ls.V0).all()
    assert ls.min_area_ratio == 0.0                       # crossings collapse onto vertices
    assert (ls.V0[:, 2] == 0.5).all() and set(ls.vertex_t.tolist()) == {1.0}
    assert np.abs(ls.B_V @ phi).max() == 0.0
    # the triangles that do not collapse tile the square z = 0.5 exactly once
    area = np.linalg.norm(face_normals(ls.V0, ls.F0), axis=1) / 2
    assert abs(area.sum() - 1.0) <= 1e-14
    sc = ls.complex()
    assert sc.is_manifold and sc.is_consistently_oriented() and sc.betti_numbers() == [1, 0, 0]


def test_not_crossing_raises():
    V, T = kuhn_grid((2, 2, 2))
    with pytest.raises(ValueError, match=r"the level set 0.0 does not cross the mesh: "
                                         r"values range \[1.0, 2.0\]"):
        marching_tets(V, T, 1.0 + V[:, 0])
    with pytest.raises(ValueError, match="does not cross"):
        marching_tets(V, T, -1.0 - V[:, 0])
    with pytest.raises(ValueError, match="does not cross"):
        marching_tets(V, T, np.full(len(V), 0.3), level=0.3)   # all >= level: all positive


# ---------------------------------------------------------------- validation and inputs


def test_nan_values_name_the_vertex():
    V, T = kuhn_grid((2, 2, 2))
    phi = V[:, 0] - 0.5
    phi[7] = np.nan
    phi[9] = np.inf
    with pytest.raises(ValueError, match="vertex 7"):
        marching_tets(V, T, phi)


@pytest.mark.parametrize("mutate, fragment", [
    (lambda V, T, f: (V[:, :2], T, f), "3 columns"),
    (lambda V, T, f: (V, T[:, :3], f), "4 columns"),
    (lambda V, T, f: (V, T.astype(float), f), "integer"),
    (lambda V, T, f: (V, T + 100, f), "index >= 27"),
    (lambda V, T, f: (V, T - 1, f), "negative"),
    (lambda V, T, f: (V, np.zeros((0, 4), dtype=np.int64), f), "empty"),
    (lambda V, T, f: (V, np.vstack([T, [[0, 1, 1, 2]]]), f), "repeats a vertex"),
    (lambda V, T, f: (V, T, f[:-1]), r"shape \(27,\)"),
    (lambda V, T, f: (V, T, f > 0), "real"),
    (lambda V, T, f: (np.where(np.arange(27)[:, None] == 4, np.nan, V), T, f), "row 4"),
])
def test_invalid_input(mutate, fragment):
    V, T = kuhn_grid((2, 2, 2))
    f = V[:, 0] - 0.5
    with pytest.raises(ValueError, match=fragment):
        marching_tets(*mutate(V, T, f))


@pytest.mark.parametrize("level", [np.nan, np.inf, "a", True, None])
def test_invalid_level(level):
    V, T = kuhn_grid((2, 2, 2))
    with pytest.raises(ValueError, match="level"):
        marching_tets(V, T, V[:, 0], level=level)


def test_inputs_are_not_modified_and_may_be_read_only():
    V, T = kuhn_grid((4, 4, 4), *BOX)
    phi = sphere_sdf(V)
    copies = [a.copy() for a in (V, T, phi)]
    for a in (V, T, phi):
        a.setflags(write=False)
    ls = marching_tets(V, T, phi)
    for a, b in zip((V, T, phi), copies, strict=True):
        assert np.array_equal(a, b)
    # results do not alias the inputs
    assert not np.shares_memory(ls.V0, V)
    # int32 T and float32 values are accepted
    ls2 = marching_tets(V.astype(np.float32), T.astype(np.int32), phi.astype(np.float32))
    assert len(ls2.V0) == len(ls.V0)


# ---------------------------------------------------------------- random values (property)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), level=st.floats(-0.5, 0.5))
def test_random_values_properties(seed, level):
    rng = np.random.default_rng(seed)
    V, T = kuhn_grid((3, 3, 2))
    V = V + 0.02 * rng.standard_normal(V.shape)           # irregular positive tets
    phi = rng.standard_normal(len(V))
    if not ((phi >= level).any() and (phi < level).any()):
        with pytest.raises(ValueError, match="does not cross"):
            marching_tets(V, T, phi, level)
        return
    ls = marching_tets(V, T, phi, level)
    assert np.abs(ls.B_V @ phi - level).max() <= 1e-13 * max(np.abs(phi).max(), 1.0)
    assert np.array_equal(ls.edges0, SimplicialComplex(ls.F0).simplices(1))
    sc = ls.complex()
    assert sc.is_manifold and sc.is_consistently_oriented()
    gC = phi[T].ravel()
    mid = 0.5 * (ls.B_V @ phi)[ls.edges0].sum(axis=1)
    assert np.abs(ls.B_F @ gC - mid).max() <= 1e-13 * max(np.abs(phi).max(), 1.0)
    n = face_normals(ls.V0, ls.F0)
    g = tet_gradients(V, T, phi)[ls.face_tet]
    big = np.linalg.norm(n, axis=1) > 1e-9 * np.linalg.norm(n, axis=1).max()
    assert (np.einsum("ij,ij->i", n, g)[big] > 0).all()


def test_corner_interpolator_is_lazy_and_independent_of_later_changes_to_T():
    """B_F is assembled on first access (it is half the cost of marching tets and only the
    edge extrapolator reads it) from private copies: changing the caller's T afterwards
    does not change it; the result is read-only and its rows sum to 1."""
    V, T = kuhn_grid((7, 7, 7), (-1, -1, -1), (1, 1, 1))
    vals = np.linalg.norm(V, axis=1) - 0.55
    T = np.array(T)
    ref = marching_tets(V, T, vals).B_F.toarray()
    ls = marching_tets(V, T, vals)
    assert "B_F" not in ls.__dict__                       # not assembled yet
    T[:] = T[::-1]                                        # the caller reuses its array
    B = ls.B_F
    assert np.array_equal(B.toarray(), ref)
    assert ls.B_F is B                                    # assembled once
    assert not B.data.flags.writeable and not B.indices.flags.writeable
    assert np.allclose(np.asarray(B.sum(axis=1)).ravel(), 1.0)
