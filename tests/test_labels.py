"""Vertex labels of any size (issue 12).

gudhi stores vertices as 32-bit ints and the face keys were built from raw labels, so large
labels gave wrong Betti numbers (2**32 wrapped to 0), a segfault (2**32 - 1 became -1) and
int64 overflow of the keys near 2**60 (a false "same simplex"). The complex now works on
vertex rows 0 .. n-1 and maps back to labels in every output. The oracle is gudhi on the
relabelled (small-label) input.
"""

import subprocess
import sys
import textwrap

import gudhi
import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dec import primitives as P
from dec.complex import SimplicialComplex

BIG = [2**31 - 1, 2**31, 2**32 - 1, 2**32, 2**40, 2**60, 2**62 + 12345, 2**63 - 1]


def _faces_from(F):
    return F[1] if isinstance(F, tuple) else F


def _gudhi_betti(rows_by_dim, dim):
    """Betti numbers by gudhi itself on small labels (the oracle)."""
    stree = gudhi.SimplexTree()
    for rows in rows_by_dim:
        for r in np.asarray(rows).tolist():
            stree.insert(r)
    stree.compute_persistence(homology_coeff_field=2, min_persistence=-1.0,
                              persistence_dim_max=True)
    b = [int(x) for x in stree.betti_numbers()][: dim + 1]
    return b + [0] * (dim + 1 - len(b))


# ---------------------------------------------------------------------- the reproducers
def test_label_2_32_is_not_merged_with_vertex_0():
    sc = SimplicialComplex([[0, 1, 2], [3, 4, 2**32]])
    assert sc.betti_numbers() == [2, 0, 0]
    assert sc.counts == (6, 6, 2)
    assert sc.vertices.tolist() == [0, 1, 2, 3, 4, 2**32]


def test_label_2_32_minus_1_does_not_crash():
    # it crashed the process (gudhi saw vertex -1): run in a child so a crash fails the test
    code = textwrap.dedent("""
        from dec.complex import SimplicialComplex
        sc = SimplicialComplex([[0, 1, 2], [1, 2, 2**32 - 1]])
        print(sc.betti_numbers(), sc.betti_numbers(3), sc.counts)
    """)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split("\n")[0] == "[1, 0, 0] [1, 0, 0] (4, 5, 2)"


@pytest.mark.parametrize("top", [2**60 - 1, 2**60, 2**61, 2**63 - 1])
def test_labels_near_2_60_have_no_false_duplicates(top):
    # the keys rank * (max label + 1) + v overflowed int64: with one vertex relabelled 2**60 - 1
    # two distinct triangles got one key ("rows 79 and 150 are the same simplex"); with 2**60
    # seven edges were merged silently (233 edges instead of 240)
    F = _faces_from(P.torus(n_major=10, n_minor=8))
    lab = np.arange(F.max() + 1)
    lab[-1] = top
    sc, ref = SimplicialComplex(lab[F]), SimplicialComplex(F)
    assert sc.counts == ref.counts == (80, 240, 160)
    assert sc.betti_numbers() == ref.betti_numbers() == [1, 2, 1]
    assert sc.genus() == 1
    assert (sc.boundary(2) != ref.boundary(2)).nnz == 0       # lab is increasing
    # random large labels everywhere
    rng = np.random.default_rng(top % 1000)
    lab = rng.choice(2**62, size=F.max() + 1, replace=False) + 2**60
    sc = SimplicialComplex(lab[F])
    assert sc.counts == ref.counts and sc.betti_numbers() == [1, 2, 1]
    # a true duplicate is still found, and named in labels
    with pytest.raises(ValueError, match=rf"rows 0 and 30 are the same simplex "
                                         rf"\[{min(lab[F[0]])}, \d+, \d+\]"):
        SimplicialComplex(np.vstack([lab[F[:30]], lab[F[:1]]]))


def test_labels_beyond_int64_are_refused_clearly():
    for bad in ([[0, 1, 2**63]], [[0, 1, 2**64]], [[0, 1, 2**70]],
                np.array([[0, 1, 2**63]], dtype=np.uint64)):
        with pytest.raises(ValueError, match=r"outside the int64 range.*2\*\*63 - 1"):
            SimplicialComplex(bad)
    with pytest.raises(ValueError, match="negative vertex index"):
        SimplicialComplex([[0, -1, 2]])
    # the largest int64 and a uint64 array that fits are fine
    assert SimplicialComplex([[0, 1, 2**63 - 1]]).vertices[-1] == 2**63 - 1
    sc = SimplicialComplex(np.array([[5, 2**40, 2**62]], dtype=np.uint64))
    assert sc.vertices.dtype == np.int64 and sc.vertices.tolist() == [5, 2**40, 2**62]


# ---------------------------------------------------------------------- generated complexes
_tri = st.lists(st.integers(0, 8), min_size=3, max_size=3, unique=True)
_complexes = st.lists(_tri, min_size=1, max_size=12, unique_by=lambda r: tuple(sorted(r)))


@settings(max_examples=60, deadline=None)
@given(rows=_complexes, seed=st.integers(0, 2**32 - 1),
       scale=st.sampled_from([2**10, 2**31, 2**33, 2**61, 2**63 - 1]))
def test_random_large_labels_match_gudhi_on_relabelled_input(rows, seed, scale):
    small = np.array(rows, dtype=np.int64)
    rng = np.random.default_rng(seed)
    # an arbitrary injective map (not increasing): orientations and orders change
    pool = rng.choice(scale, size=min(scale, 64), replace=False) if scale < 2**62 else \
        np.unique(rng.integers(0, scale, size=64, dtype=np.int64))
    lab = pool[rng.permutation(len(pool))[:9]]
    big = lab[small]
    big_in = big.copy()
    sc = SimplicialComplex(big)
    assert np.array_equal(big, big_in)                      # input not modified
    uniq = np.unique(small)
    ref = SimplicialComplex(small)                         # small labels, as gudhi sees them
    assert sc.counts == ref.counts
    assert sc.betti_numbers() == _gudhi_betti([small], 2) == ref.betti_numbers()
    assert sc.betti_numbers(3) == ref.betti_numbers(3)
    assert sc.euler_characteristic() == ref.euler_characteristic()
    assert sorted(sc.vertices.tolist()) == sorted(lab[uniq].tolist())
    for k in range(sc.dim + 1):
        S = sc.simplices(k)
        assert (np.diff(S, axis=1) > 0).all()                 # rows sorted by label
        assert sorted(map(tuple, S.tolist())) == \
            sorted(tuple(sorted(r)) for r in lab[ref.simplices(k)].tolist())
        assert np.array_equal(sc.index(k, S), np.arange(len(S)))
        assert np.array_equal(sc.index(k, S[:, ::-1]), np.arange(len(S)))
        assert np.array_equal(sc.vertices[sc.vertex_rows(k)], S)
        assert np.array_equal(sc.index(k, sc.vertex_rows(k), compact=True), np.arange(len(S)))
    # top rows keep the input order and orientation
    assert np.array_equal(np.sort(sc.top_simplices, axis=1), np.sort(big, axis=1))
    assert (sc.d(1) @ sc.d(0)).nnz == 0
    assert sc.is_orientable == ref.is_orientable and sc.is_manifold == ref.is_manifold


@settings(max_examples=30, deadline=None)
@given(rows=_complexes, offset=st.sampled_from([0, 7, 2**31, 2**32 - 9, 2**60]),
       step=st.sampled_from([1, 3, 2**20, 2**50]))
def test_increasing_relabelling_keeps_every_matrix(rows, offset, step):
    # an increasing label map keeps the sorted order: boundaries are identical, not permuted
    small = np.array(rows, dtype=np.int64)
    big = offset + step * small
    sc, ref = SimplicialComplex(big), SimplicialComplex(small)
    for k in range(sc.dim + 1):
        assert np.array_equal(sc.simplices(k), offset + step * ref.simplices(k))
        assert (sc.boundary(k) != ref.boundary(k)).nnz == 0
    assert (sc.boundary(2, oriented=True) != ref.boundary(2, oriented=True)).nnz == 0
    assert np.array_equal(sc.orientation, ref.orientation)
    assert np.array_equal(sc.top_simplices, offset + step * ref.top_simplices)
    assert sc.connected_components()[0] == ref.connected_components()[0]
    assert np.array_equal(sc.boundary_faces(), offset + step * ref.boundary_faces())


# ---------------------------------------------------------------------- every output speaks labels
def _big_torus():
    F = _faces_from(P.torus(n_major=6, n_minor=5))
    lab = 5 + 2**33 * np.arange(F.max() + 1)      # all 5 modulo 2**32 (gudhi wrapped them)
    return F, lab


def test_index_lookup_with_large_labels():
    sc = SimplicialComplex([[2**40, 5, 2**33], [5, 2**33, 9]])
    assert sc.index(0, [[5], [2**40]]).tolist() == [0, 3]
    assert sc.index(1, [[2**33, 5]]).tolist() == [sc.simplices(1).tolist().index([5, 2**33])]
    assert sc.index(2, [[9, 2**33, 5]]).tolist() == [1]                 # input row order
    assert sc.index(1, [[5, 6], [9, 2**40], [-1, 5], [5, 9]], missing="mask").tolist() == \
        [-1, -1, -1, sc.simplices(1).tolist().index([5, 9])]
    with pytest.raises(KeyError, match=r"\[9, 1099511627776\] is not a 1-simplex"):
        sc.index(1, [[2**40, 9]])
    with pytest.raises(KeyError, match=r"\[1\] is not a 0-simplex"):
        sc.index(0, [[1]])                   # 1 is a vertex row, not a label
    assert sc.index(0, [[1]], compact=True).tolist() == [1]
    with pytest.raises(KeyError, match="vertex rows"):
        sc.index(0, [[4]], compact=True)


def test_key_aliasing_is_not_a_match():
    # rank(0) * N + 5 equalled the key of edge [1, 2] when N == 3
    sc = SimplicialComplex(np.array([[0, 1, 2]]))
    assert sc.index(1, [[0, 5]], missing="mask").tolist() == [-1]
    sc = SimplicialComplex(np.array([[0, 5, 7]]))
    assert sc.index(1, [[0, 9], [0, 3]], missing="mask").tolist() == [-1, -1]


def test_identity_labels_are_not_copied():
    F = _faces_from(P.torus(n_major=6, n_minor=5))
    sc = SimplicialComplex(F)
    for k in range(3):
        assert sc.simplices(k) is sc.vertex_rows(k)
    assert np.array_equal(sc.vertices, np.arange(F.max() + 1))


def test_read_only_outputs_and_unmodified_inputs():
    F, lab = _big_torus()
    big = lab[F]
    lst = big.tolist()
    sc = SimplicialComplex(big)
    SimplicialComplex(lst)
    assert np.array_equal(big, lab[F]) and lst == lab[F].tolist()
    for arr in (sc.vertices, sc.simplices(1), sc.vertex_rows(2)):
        with pytest.raises(ValueError):
            arr[0] = 0
    top = sc.top_simplices
    want = lab[SimplicialComplex(F).top_simplices]   # lab is increasing: same swaps
    assert np.array_equal(top, want)
    top[0, 0] = 1                                    # a fresh copy: the complex is unchanged
    assert np.array_equal(sc.top_simplices, want)


def test_topology_methods_with_large_labels():
    F, lab = _big_torus()
    sc = SimplicialComplex(lab[F])
    assert sc.is_closed and sc.is_manifold and sc.is_orientable
    assert sc.genus() == 1 and sc.component_genera().tolist() == [1]
    assert sc.summary() == SimplicialComplex(F).summary()
    flipped = lab[F].copy()
    flipped[::2] = flipped[::2, ::-1]
    osc = SimplicialComplex(flipped).orient()
    assert osc.is_consistently_oriented()
    assert set(osc.vertices.tolist()) == set(lab.tolist())
    # a disc: boundary loop in labels
    D = F[:5]
    disc = SimplicialComplex(lab[D])
    bc = disc.boundary_complex()
    assert set(bc.vertices.tolist()) <= set(lab.tolist())
    assert np.array_equal(bc.simplices(1), np.sort(disc.boundary_faces(), axis=1)[
        np.lexsort(np.sort(disc.boundary_faces(), axis=1).T[::-1])])


def test_manifold_messages_name_labels():
    v = 2**45
    bowtie = [[v, 1, 2], [v, 3, 4]]                     # two fans at vertex v
    sc = SimplicialComplex(bowtie)
    with pytest.raises(Exception, match=rf"vertex \[{v}\] is a pinch point"):
        sc.require_manifold()
    fin = SimplicialComplex([[v, 1, 2], [v, 1, 3], [v, 1, 4]])
    assert str(v) in fin._manifold_problem()


def test_to_simplex_tree_large_labels():
    sc = SimplicialComplex([[0, 1, 2**32], [1, 2, 2**32]])
    with pytest.raises(ValueError, match="32-bit"):
        sc.to_simplex_tree()
    st_c = sc.to_simplex_tree(compact=True)
    tri = sorted(s for s, _ in st_c.get_simplices() if len(s) == 3)
    assert tri == sorted(sc.vertex_rows(2).tolist())
    assert sorted(sc.vertices[tri].tolist()) == sorted(sc.simplices(2).tolist())
    ok = SimplicialComplex([[0, 1, 2**31 - 1]])       # the largest label gudhi stores
    tree = ok.to_simplex_tree()       # held: gudhi's get_simplices on a temporary crashes
    assert sorted(s for s, _ in tree.get_simplices() if len(s) == 3) == [[0, 1, 2**31 - 1]]


def test_simplex_tree_input_with_sparse_labels():
    stree = gudhi.SimplexTree()
    stree.insert([10, 2**30, 2**31 - 1])
    stree.insert([7, 10])
    sc = SimplicialComplex(stree)
    assert sc.vertices.tolist() == [7, 10, 2**30, 2**31 - 1]
    assert sc.counts == (4, 4, 1) and sc.betti_numbers() == [1, 0, 0]


def test_points_are_indexed_by_label():
    small = np.array([[0, 1, 2], [1, 3, 2]])
    lab = np.array([0, 5, 7, 11])
    V = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    Vbig = np.zeros((12, 2))
    Vbig[lab] = V
    sc = SimplicialComplex(lab[small], points=Vbig)
    ref = SimplicialComplex(small, points=V)
    for k in range(3):
        assert np.allclose(sc.star(k).diagonal(), ref.star(k).diagonal())
    assert np.allclose(sc.laplacian(0).toarray(), ref.laplacian(0).toarray())
    with pytest.raises(ValueError, match="largest vertex label is 11"):
        SimplicialComplex(lab[small], points=V)
    G = sc.to_networkx()
    assert sorted(G.nodes) == lab.tolist()
    assert np.array_equal(G.nodes[11]["position"], [1.0, 1.0])


def test_networkx_round_trip_with_large_labels():
    G = nx.cycle_graph(6)
    G = nx.relabel_nodes(G, {i: 2**50 + 7 * i for i in G})
    sc = SimplicialComplex.from_networkx(G)
    assert sc.node_labels is None
    assert sc.vertices.tolist() == sorted(G.nodes)
    assert sc.betti_numbers() == [1, 1]
    H = sc.to_networkx()
    assert set(H.nodes) == set(G.nodes) and {frozenset(e) for e in H.edges} == \
        {frozenset(e) for e in G.edges}
    # nodes beyond int64 are relabelled, keeping the originals
    G2 = nx.relabel_nodes(nx.path_graph(3), {0: 2**64, 1: 1, 2: 2})
    sc2 = SimplicialComplex.from_networkx(G2)
    assert sc2.node_labels == list(G2) and sc2.counts == (3, 2)
    # sparse integer nodes with positions: relabelled (points are indexed by label)
    G3 = nx.path_graph(3)
    G3 = nx.relabel_nodes(G3, {0: 0, 1: 2**40, 2: 5})
    for i, v in enumerate(G3):
        G3.nodes[v]["position"] = (float(i), 0.0)
    sc3 = SimplicialComplex.from_networkx(G3)
    assert sc3.node_labels == list(G3) and sc3.points.shape == (3, 2)


def test_general_cohomology_basis_with_labels_beyond_int32():
    """``cohomology_basis(method="general")`` fed gudhi the labels (2**32 - 1 segfaulted);
    it now builds its filtration on vertex rows. Run in a child: a crash fails the test."""
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from dec import SimplicialComplex, primitives as P\n"
        "from dec.cohomology import cohomology_basis\n"
        "V, F = P.torus(n_major=10, n_minor=6)\n"
        "a = cohomology_basis(SimplicialComplex(F), method='general')\n"
        "for off in (2**31 + 5, 2**32 - 1 - int(F.max()), 2**60):\n"
        "    b = cohomology_basis(SimplicialComplex(F + off), method='general')\n"
        "    assert b.shape == a.shape == (180, 2) and np.array_equal(a, b), off\n"
        "print('ok')\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "ok", (r.returncode, r.stderr[-2000:])
