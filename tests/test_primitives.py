"""Tests of the test-mesh generators in ``dec.primitives`` (numpy, scipy and gudhi only)."""

from __future__ import annotations

import gudhi
import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from dec import primitives as P

# --------------------------------------------------------------------------- helpers


def edges_of(F):
    """Unique undirected edges of triangles, and for each edge the number of triangles."""
    e = np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    E, counts = np.unique(e, axis=0, return_counts=True)
    return E, counts


def faces_of(T):
    """Unique triangles of tetrahedra, and for each the number of tetrahedra."""
    f = np.sort(T[:, [1, 2, 3, 0, 2, 3, 0, 1, 3, 0, 1, 2]].reshape(-1, 3), axis=1)
    return np.unique(f, axis=0, return_counts=True)


def euler_surface(V, F):
    return len(V) - len(edges_of(F)[0]) + len(F)


def euler_tets(V, T):
    Fu, _ = faces_of(T)
    return len(V) - len(edges_of(Fu)[0]) + len(Fu) - len(T)


def tri_areas(V, F):
    p = V[F]
    return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


def signed_volume(V, F):
    return np.linalg.det(V[F]).sum() / 6.0


def tet_volumes(V, T):
    p = V[T]
    return np.linalg.det(p[:, 1:] - p[:, :1]) / 6.0


def betti(S, p, length):
    st = gudhi.SimplexTree()
    st.insert_batch(np.asarray(S).T, np.zeros(len(S)))
    st.compute_persistence(homology_coeff_field=p, persistence_dim_max=True)
    b = list(st.betti_numbers())
    return b + [0] * (length - len(b))


def check_arrays(V, S, k):
    """dtype, shape, index range, simplicial complex, every vertex referenced."""
    assert isinstance(V, np.ndarray) and isinstance(S, np.ndarray)
    assert V.dtype == np.float64 and V.ndim == 2 and V.shape[1] == 3
    assert S.dtype == np.int64 and S.ndim == 2 and S.shape[1] == k
    assert np.isfinite(V).all()
    assert S.min() >= 0 and S.max() < len(V)
    srt = np.sort(S, axis=1)
    assert (np.diff(srt, axis=1) > 0).all(), "repeated vertex within a simplex"
    assert len(np.unique(srt, axis=0)) == len(S), "two simplices with the same vertex set"
    assert np.array_equal(np.unique(S), np.arange(len(V))), "unreferenced vertex"


def check_surface(V, F, chi, *, closed, orientable):
    check_arrays(V, F, 3)
    assert euler_surface(V, F) == chi
    _, counts = edges_of(F)
    if closed:
        assert (counts == 2).all()
    else:
        assert set(np.unique(counts)) <= {1, 2}
    if orientable:
        d = F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        assert len(np.unique(d, axis=0)) == len(d), "a directed edge appears twice"
        if closed:
            assert signed_volume(V, F) > 0
    a = tri_areas(V, F)
    assert a.min() > 1e-6 * a.mean()


def check_vertex_links(V, F):
    """Around each vertex the triangles form a single fan closing into one cycle."""
    nf = len(F)
    corner_v = F.ravel()
    nxt = F[:, [1, 2, 0]].ravel()
    prv = F[:, [2, 0, 1]].ravel()
    corners = np.arange(3 * nf)
    # a corner touches the edges (v, next) and (v, prev); corners sharing such an edge at v
    # are adjacent around v
    keys = np.concatenate([corner_v * len(V) + nxt, corner_v * len(V) + prv])
    owner = np.concatenate([corners, corners])
    order = np.argsort(keys, kind="stable")
    keys, owner = keys[order], owner[order]
    _, cnt = np.unique(keys, return_counts=True)
    assert (cnt == 2).all()
    a, b = owner[0::2], owner[1::2]
    G = coo_matrix((np.ones(len(a)), (a, b)), shape=(3 * nf, 3 * nf))
    ncomp, labels = connected_components(G, directed=False)
    assert ncomp == len(V)
    # each component consists of the corners of one vertex
    comp_vertex = np.full(ncomp, -1)
    comp_vertex[labels] = corner_v
    assert np.array_equal(comp_vertex[labels], corner_v)


# --------------------------------------------------------------------------- surfaces

SURFACES = {
    "icosphere-1": (lambda: P.icosphere(1), 2, True, True),
    "icosphere-3": (lambda: P.icosphere(3, radius=2.5), 2, True, True),
    "torus-default": (P.torus, 0, True, True),
    "torus-3x3": (lambda: P.torus(R=2.0, r=0.5, n_major=3, n_minor=3), 0, True, True),
    "torus-7x5": (lambda: P.torus(n_major=7, n_minor=5), 0, True, True),
    "klein-default": (P.klein_bottle, 0, True, False),
    "klein-3x3": (lambda: P.klein_bottle(3, 3), 0, True, False),
    "klein-5x7": (lambda: P.klein_bottle(5, 7), 0, True, False),
    "rp2": (P.projective_plane, 1, True, False),
    "moebius-default": (P.moebius_strip, 0, False, False),
    "moebius-3": (lambda: P.moebius_strip(3, width=0.5), 0, False, False),
    "single_triangle": (P.single_triangle, 1, False, True),
    "two_triangles": (P.two_triangles, 1, False, True),
}


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_surface_invariants(name):
    make, chi, closed, orientable = SURFACES[name]
    V, F = make()
    check_surface(V, F, chi, closed=closed, orientable=orientable)


@pytest.mark.parametrize("g", [0, 1, 2, 3, 10])
@pytest.mark.parametrize("resolution", [1, 2])
def test_genus_surface(g, resolution):
    V, F = P.genus_surface(g, resolution=resolution)
    check_surface(V, F, 2 - 2 * g, closed=True, orientable=True)
    check_vertex_links(V, F)


def test_genus_surface_12_and_unsmoothed():
    V, F = P.genus_surface(12)
    check_surface(V, F, -22, closed=True, orientable=True)
    V0, F0 = P.genus_surface(2, resolution=2, smooth=0)
    check_surface(V0, F0, -2, closed=True, orientable=True)
    assert np.array_equal(V0, np.round(V0 * 2) / 2)  # lattice points of the sub-voxels
    # the unsmoothed slab: (5 x 3 x 1) minus 2 unit holes
    assert signed_volume(V0, F0) == pytest.approx(13.0)


def test_genus_surface_smoothing_breaks_right_angles():
    def right_fraction(V, F):
        p = V[F]
        u = p[:, [1, 2, 0]] - p
        w = p[:, [2, 0, 1]] - p
        c = np.einsum("fki,fki->fk", u, w) / (
            np.linalg.norm(u, axis=2) * np.linalg.norm(w, axis=2))
        return np.mean(np.abs(c) < 1e-3)

    assert right_fraction(*P.genus_surface(1, smooth=0)) == pytest.approx(1 / 3)
    V, F = P.genus_surface(1)
    assert right_fraction(V, F) < 0.1
    # Taubin smoothing keeps the volume close to that of the voxel solid (8)
    assert 6.0 < signed_volume(V, F) < 9.0


def test_icosphere_sizes_and_radius():
    for k in range(4):
        V, F = P.icosphere(k, radius=3.0)
        assert V.shape == (10 * 4**k + 2, 3) and F.shape == (20 * 4**k, 3)
        np.testing.assert_allclose(np.linalg.norm(V, axis=1), 3.0)
    V0, F0 = P.icosphere(0)
    assert len(V0) == 12 and len(F0) == 20
    a = tri_areas(V0, F0)
    np.testing.assert_allclose(a, a[0])
    assert signed_volume(*P.icosphere(4)) == pytest.approx(4 / 3 * np.pi, rel=5e-3)


def test_torus_sizes():
    V, F = P.torus(R=2.0, r=0.5, n_major=10, n_minor=6)
    assert V.shape == (60, 3) and F.shape == (120, 3)
    rho = np.hypot(np.hypot(V[:, 0], V[:, 1]) - 2.0, V[:, 2])
    np.testing.assert_allclose(rho, 0.5)


def test_moebius_boundary_is_one_circle():
    n = 12
    V, F = P.moebius_strip(n)
    assert V.shape == (3 * n, 3) and F.shape == (4 * n, 3)
    E, counts = edges_of(F)
    B = E[counts == 1]
    assert len(B) == 2 * n
    G = coo_matrix((np.ones(len(B)), (B[:, 0], B[:, 1])), shape=(len(V), len(V)))
    deg = np.bincount(B.ravel(), minlength=len(V))
    assert set(np.unique(deg[deg > 0])) == {2}
    used = np.unique(B)
    _, labels = connected_components(G, directed=False)
    assert len(np.unique(labels[used])) == 1


# --------------------------------------------------------------------------- homology


@pytest.mark.parametrize(("make", "b2", "b3"), [
    (P.klein_bottle, [1, 2, 1], [1, 1, 0]),
    (lambda: P.klein_bottle(3, 4), [1, 2, 1], [1, 1, 0]),
    (P.projective_plane, [1, 1, 1], [1, 0, 0]),
    (P.torus, [1, 2, 1], [1, 2, 1]),
    (lambda: P.torus(n_major=3, n_minor=3), [1, 2, 1], [1, 2, 1]),
    (lambda: P.genus_surface(3), [1, 6, 1], [1, 6, 1]),
    (P.moebius_strip, [1, 1, 0], [1, 1, 0]),
    (P.icosphere, [1, 0, 1], [1, 0, 1]),
])
def test_surface_betti(make, b2, b3):
    _, F = make()
    assert betti(F, 2, 3) == b2
    assert betti(F, 3, 3) == b3


@pytest.mark.parametrize(("make", "expected"), [
    (P.thick_torus, [1, 2, 1, 0]),
    (lambda: P.thick_torus(n_major=3, n_minor=3, n_layers=1), [1, 2, 1, 0]),
    (P.tet_ball, [1, 0, 0, 0]),
    (P.solid_torus, [1, 1, 0, 0]),
    (lambda: P.solid_torus(n_major=3, n_cross=1), [1, 1, 0, 0]),
    (lambda: P.kuhn_grid((3, 2, 2)), [1, 0, 0, 0]),
])
def test_tet_betti(make, expected):
    _, T = make()
    assert betti(T, 2, 4) == expected


# --------------------------------------------------------------------------- tetrahedra


def check_tets(V, T, chi):
    check_arrays(V, T, 4)
    vol = tet_volumes(V, T)
    assert vol.min() > 0
    assert vol.min() > 1e-6 * vol.mean()
    _, counts = faces_of(T)
    assert counts.max() <= 2
    assert euler_tets(V, T) == chi


def boundary_triangles(T):
    Fu, counts = faces_of(T)
    return Fu[counts == 1]


def test_single_tet():
    V, T = P.single_tet()
    check_tets(V, T, 1)
    assert T.tolist() == [[0, 1, 2, 3]]
    np.testing.assert_array_equal(V, [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    assert tet_volumes(V, T)[0] == pytest.approx(1 / 6)


@pytest.mark.parametrize("shape", [(1, 1, 1), (2, 3, 4)])
def test_kuhn_grid(shape):
    lower, upper = (-1.0, 0.5, 2.0), (1.0, 2.0, 2.5)
    V, T = P.kuhn_grid(shape, lower, upper)
    nx, ny, nz = shape
    assert V.shape == ((nx + 1) * (ny + 1) * (nz + 1), 3)
    assert T.shape == (6 * nx * ny * nz, 4)
    check_tets(V, T, 1)
    vol = tet_volumes(V, T)
    assert vol.sum() == pytest.approx(2.0 * 1.5 * 0.5, rel=1e-12)
    np.testing.assert_allclose(vol, vol[0])  # all Kuhn tets are congruent
    # conforming: every boundary face of the box is split into 2 triangles per square
    B = boundary_triangles(T)
    assert len(B) == 4 * (nx * ny + ny * nz + nx * nz)
    Vb = np.unique(B)
    assert len(Vb) - len(edges_of(B)[0]) + len(B) == 2
    # all 6 tets of a cube share its main diagonal
    assert np.all(T[:6, 0] == T[0, 0]) and np.all(T[:6, 3] == T[0, 3])


def test_kuhn_grid_keep():
    keep = np.zeros((3, 3, 1), dtype=bool)
    keep[:, 0] = True
    keep[0, :] = True  # an L of 5 cubes
    keep_copy = keep.copy()
    V, T = P.kuhn_grid((3, 3, 1), keep=keep)
    assert np.array_equal(keep, keep_copy)
    assert T.shape == (30, 4)
    check_tets(V, T, 1)
    assert tet_volumes(V, T).sum() == pytest.approx(5 / 9)
    # cubes touching only along an edge still give a valid (non-manifold) complex
    keep2 = np.zeros((2, 2, 1), dtype=bool)
    keep2[0, 0, 0] = keep2[1, 1, 0] = True
    V2, T2 = P.kuhn_grid((2, 2, 1), keep=keep2)
    check_arrays(V2, T2, 4)
    assert len(V2) == 14 and len(T2) == 12


@pytest.mark.parametrize("resolution", [1, 2, 4, 7])
def test_tet_ball(resolution):
    V, T = P.tet_ball(resolution)
    assert V.shape == ((resolution + 1) ** 3, 3) and T.shape == (6 * resolution**3, 4)
    check_tets(V, T, 1)
    assert np.linalg.norm(V, axis=1).max() == pytest.approx(1.0)
    B = boundary_triangles(T)
    np.testing.assert_allclose(np.linalg.norm(V[np.unique(B)], axis=1), 1.0)
    vol = tet_volumes(V, T).sum()
    assert vol < 4 / 3 * np.pi
    if resolution >= 4:
        assert vol > 0.9 * 4 / 3 * np.pi


@pytest.mark.parametrize("kw", [{}, {"n_major": 3, "n_minor": 3, "n_layers": 1},
                                {"R": 2.0, "r": 0.7, "thickness": 0.4, "n_major": 9,
                                 "n_minor": 5, "n_layers": 3}])
def test_thick_torus(kw):
    V, T = P.thick_torus(**kw)
    nM, nm, nl = kw.get("n_major", 16), kw.get("n_minor", 8), kw.get("n_layers", 2)
    assert V.shape == (nM * nm * (nl + 1), 3) and T.shape == (6 * nM * nm * nl, 4)
    check_tets(V, T, 0)
    B = boundary_triangles(T)
    assert len(B) == 4 * nM * nm
    Vb = np.unique(B)
    assert len(Vb) - len(edges_of(B)[0]) + len(B) == 0
    # two components (inner and outer torus), each a closed surface with chi 0
    G = coo_matrix((np.ones(2 * len(B)), (B[:, [0, 1]].ravel(), B[:, [1, 2]].ravel())),
                   shape=(len(V), len(V)))
    _, labels = connected_components(G, directed=False)
    comps = np.unique(labels[Vb])
    assert len(comps) == 2
    for c in comps:
        Bc = B[labels[B[:, 0]] == c]
        assert len(np.unique(Bc)) - len(edges_of(Bc)[0]) + len(Bc) == 0
        assert (edges_of(Bc)[1] == 2).all()


def test_thick_torus_volume():
    R, r, t = 1.0, 0.4, 0.15
    V, T = P.thick_torus(R, r, t, n_major=64, n_minor=32, n_layers=1)
    assert tet_volumes(V, T).sum() == pytest.approx(4 * np.pi**2 * R * r * t, rel=0.01)


@pytest.mark.parametrize("kw", [{}, {"n_major": 3, "n_cross": 1},
                                {"R": 3.0, "r": 1.0, "n_major": 7, "n_cross": 3}])
def test_solid_torus(kw):
    V, T = P.solid_torus(**kw)
    nM, nc = kw.get("n_major", 16), kw.get("n_cross", 4)
    R, r = kw.get("R", 1.0), kw.get("r", 0.4)
    assert V.shape == (nM * (nc + 1) ** 2, 3) and T.shape == (6 * nM * nc**2, 4)
    check_tets(V, T, 0)
    B = boundary_triangles(T)
    assert len(np.unique(B)) - len(edges_of(B)[0]) + len(B) == 0
    # prisms over an inscribed polygon: volume = 2 pi R (2r)^2 * sin(2 pi/n) / (2 pi/n)
    x = 2 * np.pi / nM
    assert tet_volumes(V, T).sum() == pytest.approx(2 * np.pi * R * 4 * r * r * np.sin(x) / x)


# --------------------------------------------------------------------------- fixtures


def test_tiny_fixtures_exact():
    V, F = P.single_triangle()
    np.testing.assert_array_equal(V, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    assert F.tolist() == [[0, 1, 2]]
    V, F = P.two_triangles()
    np.testing.assert_array_equal(V, [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    assert F.tolist() == [[0, 1, 2], [1, 3, 2]]
    p = V[F]
    assert (np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2] > 0).all()
    V, F = P.projective_plane()
    assert V.shape == (6, 3) and F.shape == (10, 3)
    assert len(edges_of(F)[0]) == 15  # the complete graph K6


ALL_MAKERS = [P.icosphere, P.torus, lambda: P.genus_surface(1), lambda: P.kuhn_grid((2, 2, 2)),
              P.tet_ball, P.thick_torus, P.solid_torus, P.moebius_strip, P.klein_bottle,
              P.projective_plane, P.two_triangles, P.single_triangle, P.single_tet]


@pytest.mark.parametrize("i", range(len(ALL_MAKERS)))
def test_fresh_arrays(i):
    make = ALL_MAKERS[i]
    V1, S1 = make()
    V2, S2 = make()
    assert not np.shares_memory(V1, V2) and not np.shares_memory(S1, S2)
    V1[:] = np.nan
    S1[:] = -1
    V3, S3 = make()
    np.testing.assert_array_equal(V2, V3)
    np.testing.assert_array_equal(S2, S3)


def test_all_names():
    assert sorted(P.__all__) == sorted([
        "icosphere", "torus", "genus_surface", "kuhn_grid", "tet_ball", "thick_torus",
        "solid_torus", "moebius_strip", "klein_bottle", "projective_plane", "two_triangles",
        "single_triangle", "single_tet"])
    for name in P.__all__:
        f = getattr(P, name)
        assert "Examples" in f.__doc__ and "Returns" in f.__doc__


# --------------------------------------------------------------------------- bad arguments


@pytest.mark.parametrize(("call", "match"), [
    (lambda: P.icosphere(-1), "subdivisions"),
    (lambda: P.icosphere(1.5), "subdivisions"),
    (lambda: P.icosphere(True), "subdivisions"),
    (lambda: P.icosphere(1, radius=-1.0), "radius"),
    (lambda: P.icosphere(1, radius=0.0), "radius"),
    (lambda: P.icosphere(1, radius=np.nan), "radius"),
    (lambda: P.torus(n_major=2), "n_major"),
    (lambda: P.torus(n_minor=1), "n_minor"),
    (lambda: P.torus(R=0.3, r=0.4), "R > r"),
    (lambda: P.torus(r=-0.1), "r must"),
    (lambda: P.genus_surface(-1), "g must"),
    (lambda: P.genus_surface(1, resolution=0), "resolution"),
    (lambda: P.genus_surface(1, smooth=-2), "smooth"),
    (lambda: P.genus_surface("2"), "g must"),
    (lambda: P.kuhn_grid((0, 1, 1)), "shape"),
    (lambda: P.kuhn_grid((2, 2)), "shape"),
    (lambda: P.kuhn_grid(3), "shape"),
    (lambda: P.kuhn_grid((1, 1, 1), lower=(0, 0, 1), upper=(1, 1, 1)), "lower < upper"),
    (lambda: P.kuhn_grid((1, 1, 1), lower=(0, 0)), "3 entries"),
    (lambda: P.kuhn_grid((2, 1, 1), keep=np.ones((1, 1, 1), bool)), "keep must have shape"),
    (lambda: P.kuhn_grid((2, 1, 1), keep=np.ones((2, 1, 1))), "boolean"),
    (lambda: P.kuhn_grid((2, 1, 1), keep=np.zeros((2, 1, 1), bool)), "no cube"),
    (lambda: P.tet_ball(0), "resolution"),
    (lambda: P.thick_torus(n_major=2), "n_major"),
    (lambda: P.thick_torus(n_minor=2), "n_minor"),
    (lambda: P.thick_torus(n_layers=0), "n_layers"),
    (lambda: P.thick_torus(thickness=0.0), "thickness"),
    (lambda: P.thick_torus(r=0.1, thickness=0.3), "thickness must be < 2r"),
    (lambda: P.thick_torus(R=0.45), "R > r"),
    (lambda: P.solid_torus(n_major=2), "n_major"),
    (lambda: P.solid_torus(n_cross=0), "n_cross"),
    (lambda: P.solid_torus(R=0.4, r=0.4), "R > r"),
    (lambda: P.moebius_strip(2), "n must"),
    (lambda: P.moebius_strip(width=-0.1), "width"),
    (lambda: P.moebius_strip(width=2.0), "width"),
    (lambda: P.klein_bottle(2, 6), "n must"),
    (lambda: P.klein_bottle(8, 2), "m must"),
])
def test_bad_arguments(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_staggered_torus_is_acute_and_outward():
    from dec import SimplicialComplex
    from dec.metric import non_positive_star_entries

    for n in (8, 16):
        V, F = P.torus(n_major=2 * n, n_minor=n, staggered=True)
        sc = SimplicialComplex(F, points=V)
        assert sc.betti_numbers() == [1, 2, 1] and sc.is_consistently_oriented()
        assert non_positive_star_entries(sc, "circumcentric") == {0: 0, 1: 0, 2: 0}
        a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
        assert np.einsum("ij,ij->i", a, np.cross(b, c)).sum() > 0          # outward
        for p, q, r in ((a, b, c), (b, c, a), (c, a, b)):                   # all angles acute
            assert (np.einsum("ij,ij->i", q - p, r - p) > 0).all()
