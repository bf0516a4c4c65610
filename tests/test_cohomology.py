"""H^1 bases (dec.cohomology): closed, non-exact, independent, dual to integer cycles."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dec import SimplicialComplex, TopologyError
from dec.cohomology import (
    LARGE_PRIME,
    CohomologyGenerators,
    cohomology_basis,
    cohomology_generators,
)
from dec.solvers import SingularSPDSolver

# ---------------------------------------------------------------- meshes built inline


def torus_grid(n: int, m: int, offset: int = 0) -> np.ndarray:
    """n x m periodic grid, two triangles per quad (a torus, chi = 0)."""
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")

    def v(a, b):
        return offset + (a % n) * m + (b % m)

    a, b, c, d = v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)
    return np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                           np.stack([a, c, d], -1).reshape(-1, 3)])


def torus_points(n: int, m: int, R: float = 2.0, r: float = 0.7) -> np.ndarray:
    u, w = np.meshgrid(2 * np.pi * np.arange(n) / n, 2 * np.pi * np.arange(m) / m, indexing="ij")
    return np.stack([(R + r * np.cos(w)) * np.cos(u), (R + r * np.cos(w)) * np.sin(u),
                     r * np.sin(w)], -1).reshape(-1, 3)


def klein_grid(n: int, m: int) -> np.ndarray:
    """n x m grid, periodic in i, and (i, m) glued to (-i mod n, 0): a Klein bottle."""
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")

    def v(a, b):
        a = np.where(b >= m, -a, a)
        return (a % n) * m + (b % m)

    a, b, c, d = v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)
    return np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                           np.stack([a, c, d], -1).reshape(-1, 3)])


def annulus_grid(n: int, m: int) -> np.ndarray:
    """Periodic in i only, j in [0, m]: an open annulus (b1 = 1, two boundary loops)."""
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")

    def v(a, b):
        return (a % n) * (m + 1) + b

    a, b, c, d = v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)
    return np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                           np.stack([a, c, d], -1).reshape(-1, 3)])


def kuhn_tets(shape, periodic) -> np.ndarray:
    """Kuhn (Freudenthal) triangulation of a grid of hexahedra, 6 tets per hex, with periodic
    axes wrapped by index (translation-invariant, so the wrap is consistent)."""
    ncell = [s if p else s - 1 for s, p in zip(shape, periodic, strict=True)]
    cells = np.stack(np.meshgrid(*[np.arange(c) for c in ncell], indexing="ij"),
                     -1).reshape(-1, 3)

    def vid(P):
        P = np.where(np.array(periodic), P % np.array(shape), P)
        return (P[:, 0] * shape[1] + P[:, 1]) * shape[2] + P[:, 2]

    tets = []
    for perm in itertools.permutations(range(3)):
        P = cells.copy()
        cols = [vid(P)]
        for ax in perm:
            P = P.copy()
            P[:, ax] += 1
            cols.append(vid(P))
        tets.append(np.stack(cols, 1))
    return np.concatenate(tets)


def voxel_surface(occ: np.ndarray) -> np.ndarray:
    """Boundary of a union of unit voxels (occ[x, y, z] True), each quad as two triangles."""
    occ = np.pad(occ, 1)
    _, sy, sz = (s + 1 for s in occ.shape)     # vertex grid is one larger than voxels

    def vid(p):
        return (p[..., 0] * sy + p[..., 1]) * sz + p[..., 2]

    quads = []
    for ax in range(3):
        diff = np.diff(occ.astype(np.int8), axis=ax) != 0
        idx = np.argwhere(diff)
        idx[:, ax] += 1                       # the face lies at coordinate idx[ax] + 1
        u, w = [a for a in range(3) if a != ax]
        eu, ew = np.eye(3, dtype=np.int64)[u], np.eye(3, dtype=np.int64)[w]
        corners = [idx, idx + eu, idx + eu + ew, idx + ew]
        quads.append(np.stack([vid(c) for c in corners], 1))
    Q = np.concatenate(quads)
    return np.concatenate([Q[:, [0, 1, 2]], Q[:, [0, 2, 3]]])


def genus2_surface() -> np.ndarray:
    occ = np.ones((5, 3, 1), dtype=bool)
    occ[1, 1, 0] = occ[3, 1, 0] = False
    return voxel_surface(occ)


def octahedron() -> np.ndarray:
    return np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                     [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])


def icosahedron() -> np.ndarray:
    # 12 vertices: 0 top, 1-5 upper ring, 6-10 lower ring, 11 bottom
    up = [(0, 1 + k, 1 + (k + 1) % 5) for k in range(5)]
    mid = [(1 + k, 6 + k, 1 + (k + 1) % 5) for k in range(5)]
    mid += [(1 + (k + 1) % 5, 6 + k, 6 + (k + 1) % 5) for k in range(5)]
    low = [(11, 6 + (k + 1) % 5, 6 + k) for k in range(5)]
    return np.array(up + mid + low)


def pseudo_projective(q: int = 3, k: int = 4) -> np.ndarray:
    """A disc whose boundary wraps q times around a k-gon: H_1 = Z/q (non-manifold)."""
    o, ring = 0, 1 + np.arange(q * k)
    circ = 1 + q * k + (np.arange(q * k + 1) % k)
    i = np.arange(q * k)
    ip = (i + 1) % (q * k)
    return np.concatenate([np.stack([np.full(q * k, o), ring[i], ring[ip]], 1),
                           np.stack([ring[i], circ[i], circ[i + 1]], 1),
                           np.stack([ring[i], ring[ip], circ[i + 1]], 1)])


MESHES = {
    "torus": lambda: SimplicialComplex(torus_grid(6, 5)),
    "genus2": lambda: SimplicialComplex(genus2_surface()),
    "octahedron": lambda: SimplicialComplex(octahedron()),
    "icosahedron": lambda: SimplicialComplex(icosahedron()),
    "two_tori": lambda: SimplicialComplex(np.concatenate([torus_grid(5, 4),
                                                          torus_grid(4, 6, offset=20)])),
    "relabelled_torus": lambda: SimplicialComplex(3 * torus_grid(5, 5) + 7),
    "thick_shell": lambda: SimplicialComplex(kuhn_tets((5, 4, 3), (True, True, False))),
    "solid_torus": lambda: SimplicialComplex(kuhn_tets((6, 3, 3), (True, False, False))),
    "cube_ball": lambda: SimplicialComplex(kuhn_tets((3, 3, 3), (False, False, False))),
    "annulus": lambda: SimplicialComplex(annulus_grid(6, 2)),
    "klein": lambda: SimplicialComplex(klein_grid(6, 5)),
    "graph": lambda: SimplicialComplex(np.array([[0, 1], [1, 2], [2, 0], [2, 3], [3, 4],
                                                 [4, 2], [7, 8]])),
    "non_pure": lambda: SimplicialComplex([torus_grid(4, 4), np.array([[3, 20], [20, 21]]),
                                           np.array([[30]])]),
}
EXPECTED_B1 = {"torus": 2, "genus2": 4, "octahedron": 0, "icosahedron": 0, "two_tori": 4,
               "relabelled_torus": 2, "thick_shell": 2, "solid_torus": 1, "cube_ball": 0,
               "annulus": 1, "klein": 1, "graph": 2, "non_pure": 2}
SURFACES = ["torus", "genus2", "octahedron", "icosahedron", "two_tori", "relabelled_torus"]


@pytest.fixture(scope="module")
def meshes():
    return {name: make() for name, make in MESHES.items()}


@pytest.fixture(scope="module")
def reference(meshes):
    """cohomology_generators(sc) with default arguments, computed once per mesh."""
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = cohomology_generators(meshes[name])
        return cache[name]

    return get


# ---------------------------------------------------------------- independent checks


def exact_part_removed(sc: SimplicialComplex, W: np.ndarray) -> np.ndarray:
    r"""W minus its projection on im d0: solve the graph Laplacian d0^T d0 f = d0^T W (kernel:
    constants per component, handled by SingularSPDSolver) and return W - d0 f."""
    d0 = sc.d(0)
    _, labels = sc.connected_components()
    solver = SingularSPDSolver((d0.T @ d0).tocsc(), labels)
    F = solver.solve(d0.T @ W)
    return W - d0 @ F


def check_basis(sc: SimplicialComplex, res: CohomologyGenerators, b1: int) -> None:
    W, Z = res.cochains, res.cycles
    nE = sc.n_simplices(1)
    assert W.shape == (nE, b1) and W.dtype == np.float64
    assert Z.shape == (nE, b1) and np.issubdtype(Z.dtype, np.integer)
    assert res.generator_edges.shape == (b1,) and res.b1 == b1
    assert len(res.tree_edges) == sc.n_simplices(0) - sc.connected_components()[0]
    if b1 == 0:
        return
    scale = np.abs(W).max()
    if sc.dim >= 2:
        assert np.abs(sc.d(1) @ W).max() <= 1e-10 * scale                 # closed
    assert np.array_equal(sc.boundary(1) @ Z, np.zeros((sc.n_simplices(0), b1)))  # cycles
    np.testing.assert_allclose(Z.T @ W, np.eye(b1), atol=1e-10)          # dual pairing
    np.testing.assert_allclose(res.pairing(), np.eye(b1), atol=1e-10)
    # generator edges: value delta on each other, zero on the spanning forest
    np.testing.assert_array_equal(W[res.generator_edges], np.eye(b1))
    assert np.abs(W[res.tree_edges]).max() == 0
    # not exact and independent modulo im d0: the harmonic-direction remainder has rank b1
    H = exact_part_removed(sc, W)
    G = H.T @ H
    ev = np.linalg.eigvalsh(G)
    assert ev.min() > 1e-6 * max(ev.max(), 1.0), ev
    assert np.all(np.linalg.norm(H, axis=0) > 1e-3)


def same_classes(sc, a: CohomologyGenerators, b: CohomologyGenerators) -> None:
    """The classes of b are an invertible (unimodular, for integral bases) combination of
    those of a: M = Z_a^T W_b and W_b - W_a M is exact."""
    M = a.cycles.T @ b.cochains
    assert abs(np.linalg.det(M)) > 0.5
    if np.array_equal(b.cochains, np.rint(b.cochains)) \
            and np.array_equal(a.cochains, np.rint(a.cochains)):
        np.testing.assert_allclose(abs(np.linalg.det(M)), 1.0, atol=1e-9)
    D = b.cochains - a.cochains @ M
    R = exact_part_removed(sc, D)
    assert np.abs(R).max() <= 1e-8 * max(1.0, np.abs(D).max())


# ---------------------------------------------------------------- tests


def test_meshes_are_what_they_claim(meshes):
    sc = meshes["genus2"]
    assert sc.is_closed and sc.is_manifold and sc.is_orientable
    assert sc.euler_characteristic() == -2
    assert meshes["klein"].is_closed and meshes["klein"].is_manifold
    assert not meshes["klein"].is_orientable
    assert meshes["klein"].betti_numbers(2) == [1, 2, 1]
    assert meshes["klein"].betti_numbers(3) == [1, 1, 0]
    assert meshes["thick_shell"].is_manifold and not meshes["thick_shell"].is_closed
    for name, sc in meshes.items():
        assert sc.betti_numbers(LARGE_PRIME)[1] == EXPECTED_B1[name], name


@pytest.mark.parametrize("name", list(MESHES))
@pytest.mark.parametrize("method", ["auto", "general"])
def test_basis_properties(meshes, reference, name, method):
    sc = meshes[name]
    res = reference(name) if method == "auto" else cohomology_generators(sc, method=method)
    b1 = sc.betti_numbers(LARGE_PRIME)[1]
    assert b1 == EXPECTED_B1[name]
    check_basis(sc, res, b1)
    want = "tree-cotree" if (method == "auto" and name in SURFACES) else "general"
    assert res.method == want
    # tree-cotree (closed orientable surfaces: no torsion) checks b1 over Z/2 only
    assert res.betti[2 if res.method == "tree-cotree" else LARGE_PRIME] == b1
    # values are exact integers on these meshes
    assert np.array_equal(res.cochains, np.rint(res.cochains))
    if method == "auto":
        np.testing.assert_array_equal(cohomology_basis(sc), res.cochains)


@pytest.mark.parametrize("name", SURFACES)
def test_tree_cotree_matches_general(meshes, reference, name):
    sc = meshes[name]
    tc = reference(name)
    assert tc.method == "tree-cotree"
    gen = cohomology_generators(sc, method="general")
    assert tc.b1 == gen.b1 == sc.betti_numbers(2)[1]
    if tc.b1:
        same_classes(sc, tc, gen)
        same_classes(sc, gen, tc)


@pytest.mark.parametrize("name", ["torus", "genus2", "two_tori", "thick_shell",
                                  "solid_torus", "annulus", "klein", "non_pure"])
@pytest.mark.parametrize("seed", [0, 1])
def test_other_spanning_trees_span_the_same_classes(meshes, reference, name, seed):
    sc = meshes[name]
    ref = reference(name)
    rng = np.random.default_rng(seed)
    w = rng.random(sc.n_simplices(1))
    mst = cohomology_generators(sc, tree=w)
    check_basis(sc, mst, ref.b1)
    assert not np.array_equal(np.sort(mst.tree_edges), np.sort(ref.tree_edges))
    same_classes(sc, ref, mst)
    root = int(rng.choice(sc.vertices))
    other = cohomology_generators(sc, root=root)
    check_basis(sc, other, ref.b1)
    same_classes(sc, ref, other)


def test_mst_uses_edge_lengths():
    n, m = 8, 5
    sc = SimplicialComplex(torus_grid(n, m), points=torus_points(n, m))
    res = cohomology_generators(sc, tree="mst")
    check_basis(sc, res, 2)
    E = sc.simplices(1)
    lengths = np.linalg.norm(sc.points[E[:, 1]] - sc.points[E[:, 0]], axis=1)
    bfs = cohomology_generators(sc)
    assert lengths[res.tree_edges].sum() <= lengths[bfs.tree_edges].sum() + 1e-12
    same_classes(sc, bfs, res)


def test_klein_bottle_uses_the_rational_b1(meshes):
    """Z/2 sees b1 = 2 (2-torsion in H_1 = Z + Z/2); the real basis has one column."""
    sc = meshes["klein"]
    res = cohomology_generators(sc)
    assert res.method == "general"
    assert res.betti == {2: 2, LARGE_PRIME: 1}
    check_basis(sc, res, 1)
    with pytest.raises(TopologyError, match="not orientable"):
        cohomology_generators(sc, method="tree-cotree")


def test_torsion_in_the_pairing_field_is_detected():
    """H_1 = Z/3: over Z/3 and Z/2 the Betti numbers differ the ambiguous way (b1 over Z/2 is
    the smaller); with the check off, the closedness verification catches it."""
    sc = SimplicialComplex(pseudo_projective(3, 4))
    assert sc.betti_numbers(3)[1] == 1 and sc.betti_numbers(2)[1] == 0
    assert cohomology_basis(sc).shape == (sc.n_simplices(1), 0)
    with pytest.raises(TopologyError, match="3-torsion"):
        cohomology_generators(sc, prime=3)
    with pytest.raises(TopologyError, match="3-torsion"):
        cohomology_generators(sc, prime=3, check_betti=False)


def test_tree_cotree_without_gudhi_check(meshes):
    sc = meshes["genus2"]
    res = cohomology_generators(sc, check_betti=False)
    assert res.method == "tree-cotree" and res.betti == {}
    check_basis(sc, res, 4)


def test_empty_basis_shapes(meshes):
    for name in ["octahedron", "icosahedron", "cube_ball"]:
        sc = meshes[name]
        W = cohomology_basis(sc)
        assert W.shape == (sc.n_simplices(1), 0)
    sc0 = SimplicialComplex(np.array([[0], [4]]))
    assert cohomology_basis(sc0).shape == (0, 0)


def test_bad_input(meshes):
    sc = meshes["torus"]
    for k in (0, 2, 3):
        with pytest.raises(NotImplementedError, match="k = 1 only"):
            cohomology_basis(sc, k=k)
    with pytest.raises(TypeError):
        cohomology_basis(sc, k="1")
    with pytest.raises(TypeError):
        cohomology_basis(torus_grid(4, 4))
    with pytest.raises(ValueError, match="method"):
        cohomology_basis(sc, method="homotopy")
    with pytest.raises(ValueError, match="tree"):
        cohomology_basis(sc, tree="dfs")
    with pytest.raises(ValueError, match=r"needs sc\.points"):
        cohomology_basis(sc, tree="mst")
    with pytest.raises(ValueError, match="shape"):
        cohomology_basis(sc, tree=np.ones(3))
    bad = np.ones(sc.n_simplices(1))
    bad[0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        cohomology_basis(sc, tree=bad)
    with pytest.raises(ValueError, match="not a vertex"):
        cohomology_basis(sc, root=10_000)
    for p in (2, 4, 46349):
        with pytest.raises(ValueError, match="prime"):
            cohomology_basis(sc, prime=p)


def test_tree_cotree_needs_a_closed_orientable_surface(meshes):
    with pytest.raises(TopologyError, match="boundary"):
        cohomology_basis(meshes["annulus"], method="tree-cotree")
    with pytest.raises(TopologyError, match="dimension 3"):
        cohomology_basis(meshes["thick_shell"], method="tree-cotree")
    # two octahedra sharing a vertex: closed (every edge in 2 triangles) but pinched
    pinched = SimplicialComplex(np.concatenate([octahedron(), octahedron() + 5]))
    assert pinched.is_closed and not pinched.is_manifold
    with pytest.raises(TopologyError, match="pinch"):
        cohomology_basis(pinched, method="tree-cotree")
    res = cohomology_generators(pinched)
    assert res.method == "general" and res.b1 == 0


def test_larger_torus_is_exact_and_fast_enough():
    sc = SimplicialComplex(torus_grid(60, 45))
    for method in ("tree-cotree", "general"):
        res = cohomology_generators(sc, method=method)
        check_basis(sc, res, 2)
        assert res.residual == 0.0


@settings(max_examples=12, deadline=None)
@given(n=st.integers(3, 7), m=st.integers(3, 7), layers=st.integers(0, 2),
       seed=st.integers(0, 2**31 - 1))
def test_random_grids_and_trees(n, m, layers, seed):
    """Tori (layers = 0) and thick shells T^2 x I (layers >= 1 hex layers): b1 = 2 for every
    size and random spanning tree, both methods, same classes."""
    if layers == 0:
        sc = SimplicialComplex(torus_grid(n, m))
    else:
        sc = SimplicialComplex(kuhn_tets((n, m, layers + 1), (True, True, False)))
    w = np.random.default_rng(seed).random(sc.n_simplices(1))
    a = cohomology_generators(sc, tree=w)
    b = cohomology_generators(sc, method="general")
    check_basis(sc, a, 2)
    check_basis(sc, b, 2)
    same_classes(sc, a, b)


@pytest.mark.parametrize("name", ["torus", "genus2", "two_tori", "relabelled_torus",
                                  "annulus_open", "holed_torus"])
def test_sparse_cochains_are_the_dense_ones_on_dual_paths(meshes, name):
    """sparse=True gives the same integers as the dense output; each cocycle is +-1 on the
    cotree edges of one dual-tree path (so at most |F| of them) and 1 on its generator."""
    import scipy.sparse as sp

    from dec import primitives as P

    if name == "annulus_open":
        sc, method = SimplicialComplex(annulus_grid(7, 3)), "tree-cotree-boundary"
    elif name == "holed_torus":
        sc, method = SimplicialComplex(P.holed_torus(3)[1]), "tree-cotree-boundary"
    else:
        sc, method = meshes[name], "tree-cotree"
    dense = cohomology_generators(sc, method=method)
    sparse = cohomology_generators(sc, method=method, sparse=True)
    assert sp.issparse(sparse.cochains) and sp.issparse(sparse.cycles)
    np.testing.assert_array_equal(sparse.cochains.toarray(), dense.cochains)
    np.testing.assert_array_equal(sparse.cycles.toarray(), dense.cycles)
    np.testing.assert_allclose(sparse.pairing(), np.eye(dense.b1), atol=0)
    check_basis(sc, dense, dense.b1)
    W = sparse.cochains.tocsc()
    assert set(np.unique(W.data)) <= {-1.0, 1.0}
    assert np.all(np.diff(W.indptr) <= sc.n_simplices(2) + 1)
    if name == "holed_torus":                                # b1 = 2g + b - 1 = 4
        assert dense.b1 == 4 and sc.betti_numbers(2)[1] == 4
