"""The sort-based build of SimplicialComplex and its vectorised topology checks, against
independent constructions: faces and boundary matrices enumerated with Python sets and dicts,
vertex/edge stars and orientations walked with a Python breadth-first search, components with
scipy on E E^T. Everything is compared exactly (integer data)."""

import itertools
from collections import defaultdict, deque

import gudhi
import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse import csgraph

from dec import SimplicialComplex
from dec import primitives as P
from dec.complex import _sort_rows, _sorted_order

rng = np.random.default_rng(7)


def _distinct_rows(m, width, n_vertices, rng):
    rows = np.array([rng.choice(n_vertices, width, replace=False) for _ in range(m)])
    _, first = np.unique(np.sort(rows, axis=1), axis=0, return_index=True)
    return rows[np.sort(first)]


def _shuffled_torus():
    _, F = P.torus(n_major=10, n_minor=6)
    perm = rng.permutation(F.max() + 1)
    F = perm[F][rng.permutation(len(F))]
    flip = rng.random(len(F)) < 0.5
    F[flip] = F[flip][:, ::-1]
    return F


CASES = {
    "torus_shuffled": _shuffled_torus,
    "thick_torus": lambda: P.thick_torus(n_major=5, n_minor=4, n_layers=2)[1],
    "random_tets": lambda: _distinct_rows(120, 4, 25, rng),
    "sparse_labels": lambda: _distinct_rows(40, 3, 14, rng) * 10**12 + 5,
    "graph": lambda: _distinct_rows(30, 2, 12, rng),
    "five_simplices": lambda: _distinct_rows(6, 6, 9, rng),
    "non_pure": lambda: [_distinct_rows(15, 3, 12, rng), _distinct_rows(10, 2, 16, rng),
                         np.array([[30]])],
    "non_pure_tets": lambda: [_distinct_rows(8, 4, 10, rng), _distinct_rows(8, 3, 12, rng)],
}


def _tree():
    st = gudhi.SimplexTree()
    for s in _distinct_rows(12, 3, 9, rng).tolist():
        st.insert(s)
    return st


def brute(top) -> dict[int, list[tuple]]:
    """Every face of every dimension, sorted lexicographically (a set, then sorted)."""
    tops = top if isinstance(top, list) else [top]
    faces = defaultdict(set)
    for arr in tops:
        for row in np.asarray(arr).tolist():
            for k in range(len(row)):
                faces[k].update(tuple(sorted(c)) for c in itertools.combinations(row, k + 1))
    return {k: sorted(v) for k, v in faces.items()}


def brute_boundary(rows_k: list[tuple], rows_km1: list[tuple]) -> np.ndarray:
    where = {s: i for i, s in enumerate(rows_km1)}
    B = np.zeros((len(rows_km1), len(rows_k)))
    for j, s in enumerate(rows_k):
        for i in range(len(s)):
            B[where[s[:i] + s[i + 1:]], j] = (-1) ** i
    return B


@pytest.mark.parametrize("name", [*CASES, "simplex_tree"])
def test_faces_and_boundaries_match_a_set_enumeration(name):
    if name == "simplex_tree":
        st = _tree()
        top = [np.array([s for s, _ in st.get_simplices() if len(s) == 3])]
        sc = SimplicialComplex(st)
    else:
        top = CASES[name]()
        sc = SimplicialComplex(top)
    faces = brute(top)
    n = sc.dim
    assert n == max(faces)
    for k in range(n + 1):
        got = [tuple(r) for r in sc.simplices(k).tolist()]
        if k < n or not isinstance(top, np.ndarray):
            assert got == faces[k]                 # lexicographic below the top
        else:
            assert got == [tuple(sorted(r)) for r in top.tolist()]    # input order on top
        if k:
            B = sc.boundary(k)
            assert B.has_sorted_indices and B.dtype == np.float64
            ref = brute_boundary(got, [tuple(r) for r in sc.simplices(k - 1).tolist()])
            assert np.array_equal(B.toarray(), ref)
            Bo = sc.boundary(k, oriented=True)
            sign = sc.orientation if k == n else np.ones(B.shape[1])
            assert np.array_equal(Bo.toarray(), ref * sign[None, :])
        assert np.array_equal(sc.index(k, sc.simplices(k)), np.arange(sc.n_simplices(k)))


@pytest.mark.parametrize("name", ["torus_shuffled", "thick_torus", "random_tets"])
def test_top_face_tables_match_index_lookups(name):
    sc = SimplicialComplex(CASES[name]())
    n = sc.dim
    top = sc.simplices(n)
    for k in range(n + 1):
        T = sc._top_faces(k)
        assert not T.flags.writeable
        for c, S in enumerate(itertools.combinations(range(n + 1), k + 1)):
            assert np.array_equal(T[:, c], sc.index(k, top[:, list(S)]))


def test_sort_rows_network_gives_the_permutation_parity():
    for width in range(1, 9):
        rows = np.array([rng.permutation(40)[:width] for _ in range(300)])
        srt, sign = _sort_rows(rows)
        assert np.array_equal(srt, np.sort(rows, axis=1))
        order = np.argsort(rows, axis=1)
        inversions = sum((order[:, i] > order[:, j]).astype(int)
                         for i, j in itertools.combinations(range(width), 2)) \
            if width > 1 else np.zeros(len(rows), dtype=int)
        assert np.array_equal(sign, np.where(inversions % 2, -1, 1))


def test_sorted_order_is_a_stable_argsort_in_both_branches():
    keys = rng.integers(0, 50, 5000)
    want = np.argsort(keys, kind="stable")
    for bound in (50, 2**62):             # packed sort; then too wide to pack: argsort
        order, skeys = _sorted_order(keys, bound)
        assert np.array_equal(order, want) and np.array_equal(skeys, keys[want])


def test_duplicate_rows_named_as_before():
    F = np.array([[0, 1, 2], [2, 3, 1], [3, 0, 2], [1, 3, 2]])
    with pytest.raises(ValueError, match=r"rows 1 and 3 are the same simplex \[1, 2, 3\]"):
        SimplicialComplex(F)


# ------------------------------------------------------------------ stars, components

def brute_star_components(sc, j: int) -> np.ndarray:
    """Components of the top simplices around each j-simplex, adjacent through a
    codimension-1 face containing the j-simplex (Python BFS)."""
    n = sc.dim
    top = [tuple(r) for r in sc.simplices(n).tolist()]
    by_face = defaultdict(list)
    for t, s in enumerate(top):
        for f in itertools.combinations(s, n):
            by_face[f].append(t)
    out = []
    for sigma in (tuple(r) for r in sc.simplices(j).tolist()):
        around = [t for t, s in enumerate(top) if set(sigma) <= set(s)]
        seen, comps = set(), 0
        for t0 in around:
            if t0 in seen:
                continue
            comps += 1
            queue = deque([t0])
            seen.add(t0)
            while queue:
                t = queue.popleft()
                for f in itertools.combinations(top[t], n):
                    if set(sigma) <= set(f):
                        for u in by_face[f]:
                            if u not in seen:
                                seen.add(u)
                                queue.append(u)
        out.append(comps)
    return np.array(out)


def _pinched():
    # two tori sharing a vertex, a bowtie at another, and an open fan
    _, F = P.torus(n_major=6, n_minor=4)
    G = F + F.max() + 1
    G[G == G.max()] = 0                       # glue a vertex of the second torus to vertex 0
    extra = np.array([[100, 101, 102], [100, 103, 104], [105, 106, 107], [105, 107, 108]])
    return np.vstack([F, G, extra])


@pytest.mark.parametrize("top", [
    _pinched(),
    P.icosphere(1)[1],
    np.array([[0, 1, 2, 3], [0, 4, 5, 6], [0, 1, 4, 7], [1, 2, 3, 8]]),
    np.array([[0, 1, 2, 3], [0, 1, 4, 5], [0, 1, 2, 6], [2, 3, 4, 5]]),
    P.thick_torus(n_major=5, n_minor=4, n_layers=1)[1],
], ids=["pinched_surfaces", "sphere", "tets_vertex", "tets_edge", "thick_torus"])
def test_star_components_match_a_breadth_first_search(top):
    sc = SimplicialComplex(top)
    assert (sc.coface_count(sc.dim - 1) <= 2).all()
    for j in range(sc.dim - 1):
        assert np.array_equal(sc._star_components(j), brute_star_components(sc, j))


def test_pinched_surface_message_names_the_first_pinch():
    sc = SimplicialComplex(_pinched())
    assert not sc.is_manifold
    assert "vertex [0] is a pinch point" in sc._manifold_problem()
    assert "2 separate fans" in sc._manifold_problem()


def brute_orientation(sc):
    """Consistent signs by BFS over the dual graph, the first simplex of each piece keeping
    its input orientation; None if some face sees the same induced sign twice."""
    n = sc.dim
    B = sc.boundary(n).tocsc()
    m = B.shape[1]
    by_face = defaultdict(list)
    for t in range(m):
        for i in range(B.indptr[t], B.indptr[t + 1]):
            by_face[B.indices[i]].append((t, B.data[i]))
    signs = np.zeros(m, dtype=int)
    for t0 in range(m):
        if signs[t0]:
            continue
        signs[t0] = sc.orientation[t0]
        queue = deque([t0])
        while queue:
            t = queue.popleft()
            for i in range(B.indptr[t], B.indptr[t + 1]):
                pairs = by_face[B.indices[i]]
                if len(pairs) != 2:
                    continue
                (a, da), (b, db) = pairs
                u, du, dt = (b, db, da) if a == t else (a, da, db)
                want = -signs[t] * dt * du
                if signs[u] == 0:
                    signs[u] = want
                    queue.append(u)
                elif signs[u] != want:
                    return None
    return signs


@pytest.mark.parametrize("top", [
    _shuffled_torus(), P.moebius_strip(7)[1], P.klein_bottle(5, 4)[1],
    np.vstack([_shuffled_torus(), P.icosphere(1)[1] + 1000]),
    P.thick_torus(n_major=5, n_minor=4, n_layers=1)[1],
], ids=["torus", "moebius", "klein", "two_pieces", "thick_torus"])
def test_orientation_signs_match_a_breadth_first_search(top):
    sc = SimplicialComplex(top)
    want = brute_orientation(sc)
    got, why = sc._orientation_signs()
    if want is None:
        assert got is None and "not orientable" in why
    else:
        assert np.array_equal(got, want)


@pytest.mark.parametrize("name", list(CASES))
def test_components_match_scipy_on_the_vertex_adjacency(name):
    sc = SimplicialComplex(CASES[name]())
    E = abs(sc.boundary(1))
    ncomp, labels = csgraph.connected_components(sp.csr_matrix(E @ E.T), directed=False)
    got = sc.connected_components()
    assert got[0] == ncomp and np.array_equal(got[1], labels)


def test_is_pure_shortcut_agrees_with_coface_counts():
    for name, build in CASES.items():
        sc = SimplicialComplex(build())
        want = all((sc.coface_count(k) > 0).all() for k in range(sc.dim))
        assert sc.is_pure == want, name


def test_build_through_the_wide_key_branch_is_the_same(monkeypatch):
    """Keys too wide to pack with their position (1e7-face meshes) take the argsort branch of
    _sorted_order; forced on small inputs, the complex comes out identical."""
    import dec.complex as complex_module

    real = complex_module._sorted_order

    def wide(keys, bound, overwrite=False):
        return real(keys, 2**62, overwrite=overwrite)

    for name in ("torus_shuffled", "thick_torus", "non_pure"):
        top = CASES[name]()
        want = SimplicialComplex(top)
        monkeypatch.setattr(complex_module, "_sorted_order", wide)
        got = SimplicialComplex(top)
        monkeypatch.setattr(complex_module, "_sorted_order", real)
        assert got.counts == want.counts
        for k in range(want.dim + 1):
            assert np.array_equal(got.simplices(k), want.simplices(k))
            assert (got.boundary(k) != want.boundary(k)).nnz == 0
        assert np.array_equal(got._lex2store[-1] if got._lex2store[-1] is not None else [],
                              want._lex2store[-1] if want._lex2store[-1] is not None else [])
