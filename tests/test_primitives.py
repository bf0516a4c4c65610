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
        "single_triangle", "single_tet", "disk", "annulus", "cylinder", "pair_of_pants",
        "holed_torus", "holed_genus_surface"])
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


# --------------------------------------------------------------------------- open surfaces

# name: (maker, genus g, number of boundary loops b)
OPEN_SURFACES = {
    "disk-default": (P.disk, 0, 1),
    "disk-1": (lambda: P.disk(1), 0, 1),
    "disk-3-sectors": (lambda: P.disk(4, n_sectors=3), 0, 1),
    "disk-8-sectors": (lambda: P.disk(5, n_sectors=8, radius=2.5), 0, 1),
    "annulus-default": (P.annulus, 0, 2),
    "annulus-1-ring": (lambda: P.annulus(n_radial=1), 0, 2),
    "annulus-plain": (lambda: P.annulus(0.5, 3.0, n_radial=5, staggered=False), 0, 2),
    "annulus-3": (lambda: P.annulus(n_radial=1, n_angular=3, staggered=False), 0, 2),
    "annulus-given-n": (lambda: P.annulus(n_radial=3, n_angular=40), 0, 2),
    "cylinder-default": (P.cylinder, 0, 2),
    "cylinder-3x1": (lambda: P.cylinder(n_angular=3, n_height=1), 0, 2),
    "cylinder-short": (lambda: P.cylinder(2.0, 0.5, n_angular=30, n_height=2), 0, 2),
    "pants-default": (P.pair_of_pants, 0, 3),
    "pants-coarse": (lambda: P.pair_of_pants(2), 0, 3),
    "pants-fine": (lambda: P.pair_of_pants(4, radius=2.0, hole_radius=0.6), 0, 3),
    "holed-torus-1": (P.holed_torus, 1, 1),
    "holed-torus-2": (lambda: P.holed_torus(2), 1, 2),
    "holed-torus-3-staggered": (
        lambda: P.holed_torus(3, n_major=32, n_minor=16, staggered=True), 1, 3),
    "holed-torus-5-coarse": (lambda: P.holed_torus(5, n_major=12, n_minor=6), 1, 5),
    "holed-genus-default": (P.holed_genus_surface, 2, 3),
    "holed-genus-0-1": (lambda: P.holed_genus_surface(0, 1), 0, 1),
    "holed-genus-1-4": (lambda: P.holed_genus_surface(1, 4), 1, 4),
    "holed-genus-3-2-res3": (lambda: P.holed_genus_surface(3, 2, resolution=3), 3, 2),
    "holed-genus-2-6-res1": (lambda: P.holed_genus_surface(2, 6, resolution=1), 2, 6),
}


def boundary_vertices(F):
    E, counts = edges_of(F)
    return np.unique(E[counts == 1])


def angles_deg(V, F):
    p = V[F]
    out = []
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        u, w = p[:, b] - p[:, a], p[:, c] - p[:, a]
        cos = np.einsum("ij,ij->i", u, w) / (np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1))
        out.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return np.stack(out, axis=1)


def normals(V, F):
    p = V[F]
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def max_edge(V, F):
    E, _ = edges_of(F)
    return np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1).max()


@pytest.mark.parametrize("name", sorted(OPEN_SURFACES))
def test_open_surface_topology(name):
    from dec import SimplicialComplex

    make, g, b = OPEN_SURFACES[name]
    V, F = make()
    check_arrays(V, F, 3)
    sc = SimplicialComplex(F, points=V)
    assert sc.is_manifold
    assert sc.is_orientable
    assert sc.is_consistently_oriented()
    assert not sc.is_closed
    assert sc.n_boundary_components() == b
    assert sc.betti_numbers() == [1, 2 * g + b - 1, 0]
    assert sc.betti_numbers(3) == [1, 2 * g + b - 1, 0]
    assert sc.euler_characteristic() == 2 - 2 * g - b == euler_surface(V, F)
    a = tri_areas(V, F)
    assert a.min() >= 1e-3 * a.mean()
    # every boundary vertex on exactly 2 boundary edges: the loops are simple
    E, counts = edges_of(F)
    deg = np.bincount(E[counts == 1].ravel(), minlength=len(V))
    assert set(np.unique(deg)) <= {0, 2}


def test_open_surfaces_docstrings_state_topology():
    for f in (P.disk, P.annulus, P.cylinder, P.pair_of_pants, P.holed_torus,
              P.holed_genus_surface):
        doc = f.__doc__
        assert "Examples" in doc and "Returns" in doc and "Raises" in doc
        assert "Genus" in doc and "boundary loop" in doc and "2g + b - 1" in doc


@pytest.mark.parametrize("i", range(6))
def test_open_surfaces_fresh_arrays(i):
    make = [P.disk, P.annulus, P.cylinder, P.pair_of_pants, P.holed_torus,
            P.holed_genus_surface][i]
    V1, F1 = make()
    V2, F2 = make()
    assert not np.shares_memory(V1, V2) and not np.shares_memory(F1, F2)
    V1[:] = np.nan
    F1[:] = -1
    V3, F3 = make()
    np.testing.assert_array_equal(V2, V3)
    np.testing.assert_array_equal(F2, F3)


# --------------------------------------------------------------------------- disk


@pytest.mark.parametrize(("n", "s", "radius"), [(8, None, 1.0), (1, None, 1.0), (20, None, 2.0),
                                                 (3, 3, 0.5), (5, 8, 1.0)])
def test_disk_geometry(n, s, radius):
    V, F = P.disk(n, n_sectors=s, radius=radius)
    k = 6 if s is None else s
    assert V.shape == (1 + k * n * (n + 1) // 2, 3) and F.shape == (k * n * n, 3)
    assert (V[:, 2] == 0).all()
    np.testing.assert_array_equal(V[0], [0.0, 0.0, 0.0])
    nz = normals(V, F)[:, 2]
    assert (nz > 0).all()                                            # counter-clockwise, +z
    assert tri_areas(V, F).sum() == pytest.approx(
        0.5 * k * n * n * (radius / n) ** 2 * np.sin(2 * np.pi / (k * n)) * n, rel=0.05)
    rad = np.hypot(V[:, 0], V[:, 1])
    Bv = boundary_vertices(F)
    assert len(Bv) == k * n
    np.testing.assert_allclose(rad[Bv], radius, rtol=0, atol=1e-14)
    assert rad.max() <= radius * (1 + 1e-15)
    # the rings are at radius * j / n
    np.testing.assert_allclose(np.round(rad * n / radius), rad * n / radius, atol=1e-12)
    if s is None:  # the hexagonal pattern: no sliver
        assert angles_deg(V, F).min() > 40.0 and angles_deg(V, F).max() < 90.0


def test_disk_area_converges():
    areas = [tri_areas(*P.disk(n)).sum() for n in (4, 8, 16)]
    err = np.pi - np.array(areas)
    assert (err > 0).all()
    assert err[1] < 0.3 * err[0] and err[2] < 0.3 * err[1]     # O(h^2)


# --------------------------------------------------------------------------- annulus


@pytest.mark.parametrize("kw", [{}, {"r_in": 0.5, "r_out": 1.5, "n_radial": 5},
                                {"r_in": 0.3, "r_out": 3.7, "n_radial": 7, "staggered": False},
                                {"n_radial": 3, "n_angular": 40}])
def test_annulus_boundary_on_circles(kw):
    V, F = P.annulus(**kw)
    r_in, r_out = kw.get("r_in", 1.0), kw.get("r_out", 2.0)
    n_r = kw.get("n_radial", 8)
    n_a = kw.get("n_angular", round(np.pi * (r_in + r_out) * n_r / (r_out - r_in)))
    assert V.shape == ((n_r + 1) * n_a, 3) and F.shape == (2 * n_r * n_a, 3)
    assert (V[:, 2] == 0).all()
    assert (normals(V, F)[:, 2] > 0).all()                           # oriented +z
    rad = np.hypot(V[:, 0], V[:, 1])
    Bv = boundary_vertices(F)
    on_in = np.abs(rad[Bv] - r_in) <= 1e-14
    on_out = np.abs(rad[Bv] - r_out) <= 1e-14
    assert (on_in | on_out).all()
    assert on_in.sum() == n_a and on_out.sum() == n_a
    inner = np.setdiff1d(np.arange(len(V)), Bv)
    assert (rad[inner] > r_in + 0.5 * (r_out - r_in) / n_r).all()
    assert (rad[inner] < r_out - 0.5 * (r_out - r_in) / n_r).all()
    assert tri_areas(V, F).sum() == pytest.approx(np.pi * (r_out**2 - r_in**2), rel=0.01)


@pytest.mark.parametrize(("r_in", "r_out"), [(1.0, 2.0), (0.5, 1.5), (1.0, 4.0)])
def test_annulus_refinement_halves_h(r_in, r_out):
    h = [max_edge(*P.annulus(r_in, r_out, n_radial=n)) for n in (4, 8, 16, 32)]
    ratios = np.array(h[:-1]) / np.array(h[1:])
    assert (np.abs(ratios - 2.0) <= 0.2).all(), ratios
    # near-square cells: the longest edge is close to the ring spacing
    assert h[-1] < 1.6 * (r_out - r_in) / 32


@pytest.mark.parametrize("n_radial", [4, 8, 16])
def test_annulus_staggered_is_acute(n_radial):
    from dec import SimplicialComplex
    from dec.metric import non_positive_star_entries

    V, F = P.annulus(n_radial=n_radial)
    assert angles_deg(V, F).max() < 85.0 and angles_deg(V, F).min() > 30.0
    sc = SimplicialComplex(F, points=V)
    assert non_positive_star_entries(sc, "circumcentric") == {0: 0, 1: 0, 2: 0}
    # the unshifted grid has nearly right angles, with zero or negative cotan weights
    V0, F0 = P.annulus(n_radial=n_radial, staggered=False)
    assert angles_deg(V0, F0).max() > 89.0
    assert non_positive_star_entries(SimplicialComplex(F0, points=V0), "circumcentric")[1] > 0


# --------------------------------------------------------------------------- cylinder


@pytest.mark.parametrize("kw", [{}, {"radius": 2.0, "height": 0.5, "n_angular": 30,
                                     "n_height": 2}, {"n_angular": 3, "n_height": 1}])
def test_cylinder_geometry(kw):
    V, F = P.cylinder(**kw)
    radius, height = kw.get("radius", 1.0), kw.get("height", 2.0)
    na, nh = kw.get("n_angular", 24), kw.get("n_height", 8)
    assert V.shape == ((nh + 1) * na, 3) and F.shape == (2 * nh * na, 3)
    np.testing.assert_allclose(np.hypot(V[:, 0], V[:, 1]), radius, rtol=1e-15)
    assert V[:, 2].min() == 0.0 and V[:, 2].max() == height
    Bv = boundary_vertices(F)
    assert np.isin(V[Bv, 2], [0.0, height]).all() and len(Bv) == 2 * na
    c = V[F].mean(axis=1)
    c[:, 2] = 0.0
    assert (np.einsum("ij,ij->i", normals(V, F), c) > 0).all()      # away from the axis
    if not kw:
        assert angles_deg(V, F).max() < 70.0


# --------------------------------------------------------------------------- holes


def original_rows(V, F, V0, F0):
    """F re-expressed in the vertex numbering of (V0, F0); checks V is a subset of V0."""
    index = {tuple(p): i for i, p in enumerate(V0)}
    m = np.array([index[tuple(p)] for p in V])
    return m[F]


def same_oriented_rows(G, F0):
    """Every row of G is a row of F0 up to a cyclic shift (same orientation)."""
    rot = np.concatenate([F0, F0[:, [1, 2, 0]], F0[:, [2, 0, 1]]])
    keys = {tuple(r) for r in rot}
    return all(tuple(r) in keys for r in G)


@pytest.mark.parametrize(("make", "base"), [
    (P.pair_of_pants, lambda: P.icosphere(3)),
    (lambda: P.holed_torus(3, R=2.0, r=0.5, n_major=40, n_minor=10),
     lambda: P.torus(R=2.0, r=0.5, n_major=40, n_minor=10)),
    (lambda: P.holed_genus_surface(2, 4), lambda: P.genus_surface(2)),
])
def test_holes_keep_the_base_mesh(make, base):
    V, F = make()
    V0, F0 = base()
    G = original_rows(V, F, V0, F0)
    assert same_oriented_rows(G, F0)                                  # orientation kept
    assert len(F) < len(F0)
    # only triangles were removed: every surviving vertex of a removed triangle is on a hole
    kept = {tuple(sorted(r)) for r in G}
    removed = np.array([r for r in F0 if tuple(sorted(r)) not in kept])
    assert len(removed) == len(F0) - len(F)
    survivors = np.intersect1d(np.unique(removed), np.unique(G))
    assert len(survivors) > 0
    assert np.array_equal(np.sort(boundary_vertices(G)), survivors)


def test_pair_of_pants_outward_and_round_holes():
    V, F = P.pair_of_pants(4, radius=2.0)
    np.testing.assert_allclose(np.linalg.norm(V, axis=1), 2.0)
    assert (np.einsum("ij,ij->i", normals(V, F), V[F].mean(axis=1)) > 0).all()
    # each loop near its own centre, at about the hole radius (1.0) from it
    a = 2 * np.pi * np.arange(3) / 3
    C = 2.0 * np.stack([np.cos(a), np.sin(a), np.zeros(3)], axis=1)
    Bv = boundary_vertices(F)
    d = np.linalg.norm(V[Bv][:, None] - C[None], axis=2)
    assert np.bincount(d.argmin(axis=1), minlength=3).min() > 10
    assert (d.min(axis=1) > 0.85).all() and (d.min(axis=1) < 1.25).all()


def test_holed_torus_outward():
    R, r = 1.0, 0.4
    V, F = P.holed_torus(4)
    c = V[F].mean(axis=1)
    core = R * c[:, :2] / np.linalg.norm(c[:, :2], axis=1, keepdims=True)
    out = c - np.concatenate([core, np.zeros((len(c), 1))], axis=1)
    assert (np.einsum("ij,ij->i", normals(V, F), out) > 0).all()
    np.testing.assert_allclose(np.hypot(np.hypot(V[:, 0], V[:, 1]) - R, V[:, 2]), r)


def fan_mesh():
    """A planar mesh whose interior vertex 0 becomes a bow-tie when the two small triangles
    (0, 1, 2) and (0, 4, 5) are removed: fan of 6 around 0 inside a ring of 6 outer points."""
    ang = np.pi / 3 * np.arange(6)
    rad = np.array([0.3, 0.3, 1.0, 0.3, 0.3, 1.0])
    inner = np.stack([rad * np.cos(ang), rad * np.sin(ang), np.zeros(6)], axis=1)
    outer = 2.5 * np.stack([np.cos(ang + np.pi / 6), np.sin(ang + np.pi / 6), np.zeros(6)], 1)
    V = np.concatenate([[[0.0, 0.0, 0.0]], inner, outer])
    k = np.arange(6)
    p, p1, q, q1 = 1 + k, 1 + (k + 1) % 6, 7 + k, 7 + (k + 1) % 6
    F = np.concatenate([np.stack([np.zeros(6, int), p, p1], 1), np.stack([p, q, p1], 1),
                        np.stack([p1, q, q1], 1)]).astype(np.int64)
    return V, F


def test_cut_holes_repairs_bow_tie():
    from dec import SimplicialComplex

    V, F = fan_mesh()
    assert (normals(V, F)[:, 2] > 0).all()
    assert SimplicialComplex(F, points=V).is_manifold
    c = np.array([[0.0, 0.0, 0.0]])
    near = np.linalg.norm(V[F].mean(axis=1), axis=1) < 0.25
    assert near.sum() == 2                                           # (0,1,2) and (0,4,5)
    bow = SimplicialComplex(F[~near], points=V)
    assert not bow.is_manifold                                       # vertex 0 is pinched
    W, G = P._cut_holes(V, F, c, 0.25)
    assert len(G) == len(F) - 4      # and one of the 2 remaining fans at vertex 0 (2 each)
    sc = SimplicialComplex(G, points=W)
    assert sc.is_manifold and sc.is_consistently_oriented()
    assert sc.n_boundary_components() == 2 and sc.betti_numbers() == [1, 1, 0]
    np.testing.assert_array_equal(W, V)                              # every vertex kept
    assert same_oriented_rows(G, F)


def test_cut_holes_errors():
    V, F = P.icosphere(2)
    with pytest.raises(ValueError, match="removes no triangle"):
        P._cut_holes(V, F, [[1.0, 0.0, 0.0]], 0.01)
    with pytest.raises(ValueError, match="overlap"):
        P._cut_holes(V, F, [[1.0, 0.0, 0.0], [0.9, 0.1, 0.0]], 0.3)
    with pytest.raises(ValueError, match="whole surface"):
        P._cut_holes(V, F, [[0.0, 0.0, 0.0]], 1.5)
    with pytest.raises(ValueError, match=r"pieces|disc"):
        P._cut_holes(V, F, [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]], 1.35)
    # a ball twice the tube radius cuts the torus tube in two: not a disc
    Vt, Ft = P.torus()
    with pytest.raises(ValueError, match=r"disc|pieces"):
        P._cut_holes(Vt, Ft, [[1.4, 0.0, 0.0]], 0.85)


# --------------------------------------------------------------------------- bad arguments


@pytest.mark.parametrize(("call", "match"), [
    (lambda: P.disk(0), "n_rings"),
    (lambda: P.disk(1.5), "n_rings"),
    (lambda: P.disk(n_sectors=2), "n_sectors"),
    (lambda: P.disk(radius=0.0), "radius"),
    (lambda: P.disk(radius=np.inf), "radius"),
    (lambda: P.annulus(r_in=0.0), "r_in"),
    (lambda: P.annulus(r_in=2.0, r_out=1.0), "r_in < r_out"),
    (lambda: P.annulus(r_in=1.0, r_out=1.0), "r_in < r_out"),
    (lambda: P.annulus(r_out=np.nan), "r_out"),
    (lambda: P.annulus(n_radial=0), "n_radial"),
    (lambda: P.annulus(n_angular=2), "n_angular"),
    (lambda: P.annulus(n_radial=True), "n_radial"),
    (lambda: P.annulus(n_radial=1, n_angular=3), "too coarse"),
    (lambda: P.cylinder(radius=-1.0), "radius"),
    (lambda: P.cylinder(height=0.0), "height"),
    (lambda: P.cylinder(n_angular=2), "n_angular"),
    (lambda: P.cylinder(n_height=0), "n_height"),
    (lambda: P.pair_of_pants(0), "subdivisions"),
    (lambda: P.pair_of_pants(radius=0.0), "radius"),
    (lambda: P.pair_of_pants(hole_radius=-0.1), "hole_radius"),
    (lambda: P.pair_of_pants(1, hole_radius=0.2), "removes no triangle"),
    (lambda: P.pair_of_pants(hole_radius=0.95), "disc|pieces|overlap"),
    (lambda: P.holed_torus(0), "holes"),
    (lambda: P.holed_torus(hole_radius=0.0), "hole_radius"),
    (lambda: P.holed_torus(R=0.3), "R > r"),
    (lambda: P.holed_torus(n_major=2), "n_major"),
    (lambda: P.holed_torus(hole_radius=0.05), "removes no triangle"),
    (lambda: P.holed_torus(hole_radius=0.85), "disc|pieces"),
    (lambda: P.holed_torus(12), "overlap|disc"),
    (lambda: P.holed_genus_surface(-1), "g must"),
    (lambda: P.holed_genus_surface(1, 0), "holes"),
    (lambda: P.holed_genus_surface(0, 3), "holes must be <= 2"),
    (lambda: P.holed_genus_surface(2, 3, resolution=0), "resolution"),
    (lambda: P.holed_genus_surface(2, 3, hole_radius=0.1), "removes no triangle"),
    (lambda: P.holed_genus_surface(2, 3, hole_radius=1.2), "overlap|disc|pieces"),
])
def test_open_surface_bad_arguments(call, match):
    with pytest.raises(ValueError, match=match):
        call()
